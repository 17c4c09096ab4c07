"""RRNN (Martinez et al.): size, the tied encoder-decoder rollout, and the training rollout's
hand-written backward against autograd."""
from __future__ import annotations

import dataclasses

import pytest
import torch

from skelrepro.models.gru_rollout import tf_gru_cell
from skelrepro.models.rrnn import RRNN, VARIANTS, RRNNConfig, parameter_count
from skelrepro.training.runs import RunConfig

SMALL = RRNNConfig(hidden=16)


def test_size():
    assert parameter_count(RRNNConfig(), 54) == 3_374_135  # 55 inputs (pose + code), GRU-1024
    assert sum(p.numel() for p in RRNN(RRNNConfig(), 54).parameters()) == 3_374_135
    assert parameter_count(VARIANTS["rrnn_no_one_hot"], 54) == sum(
        p.numel() for p in RRNN(VARIANTS["rrnn_no_one_hot"], 54).parameters())


@torch.no_grad()
def test_the_encoder_reads_all_but_the_last_observed_frame_and_the_decoder_feeds_back():
    model = RRNN(SMALL, 3, torch.Generator().manual_seed(0)).double()
    obs = torch.randn(2, 6, 3, dtype=torch.float64)
    code = torch.ones(2, 1, dtype=torch.float64)
    h = torch.zeros(2, 16, dtype=torch.float64)
    for t in range(5):
        h = tf_gru_cell(torch.cat([obs[:, t], code], -1), h, model.w_g, model.b_g, model.w_c, model.b_c)
    x = torch.cat([obs[:, 5], code], -1)
    expected = []
    for _ in range(4):
        h = tf_gru_cell(x, h, model.w_g, model.b_g, model.w_c, model.b_c)
        x = x + h @ model.w_o + model.b_o
        expected.append(x)
    torch.testing.assert_close(model.rollout(obs, 4), torch.stack(expected, 1))
    assert model.predict(obs, 4).shape == (2, 4, 3)  # the code column is not a pose dim


@pytest.mark.parametrize("one_hot", [1, 0])
def test_training_rollout_matches_autograd(one_hot, same_gradients):
    model = RRNN(dataclasses.replace(SMALL, one_hot=one_hot), 4, torch.Generator().manual_seed(1)).double()
    window = torch.randn(3, 8 + 5, 4, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    same_gradients(model, lambda: model.loss(window, 5), lambda: model.loss(window, 5, hand_written=False))


def test_bf16_matmuls_stay_close_to_fp32_and_keep_run_keys(close_in_bf16):
    window = torch.randn(16, 50 + 10, 54, generator=torch.Generator().manual_seed(2))
    close_in_bf16(lambda bf16: RRNN(dataclasses.replace(VARIANTS["rrnn"], hidden=256, bf16=bf16),
                                    54, torch.Generator().manual_seed(1)),
                  lambda model: model.loss(window, 10))
    plain = RunConfig("h36m", "walking", 10, family="rrnn", variant="rrnn")
    assert "bf16" not in plain.describe()["model"]  # fp32 runs keep their keys
