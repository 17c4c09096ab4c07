"""C-RNN: TensorFlow's GRU equations, the official shapes and initialisation, both passes."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from skelrepro.models.crnn import CRNN, VARIANTS, CRNNConfig, parameter_count, tf_gru_cell
from skelrepro.training.runs import RunConfig

SMALL = CRNNConfig(hidden=16, projection=12, fc=8)


def _sigmoid(z):
    return 1.0 / (1.0 + np.exp(-z))


def test_cell_follows_tensorflow_gru_equations():
    rng = np.random.default_rng(0)
    D, H, B = 5, 7, 3
    x, h = rng.normal(size=(B, D)), rng.normal(size=(B, H))
    w_g, b_g = rng.normal(size=(D + H, 2 * H)), rng.normal(size=2 * H)
    w_c, b_c = rng.normal(size=(D + H, H)), rng.normal(size=H)
    # written out gate by gate: reset r, update u, candidate c (reset applied before W_c)
    gates = _sigmoid(np.hstack([x, h]) @ w_g + b_g)
    r, u = gates[:, :H], gates[:, H:]
    c = np.tanh(np.hstack([x, r * h]) @ w_c + b_c)
    expected = u * h + (1.0 - u) * c
    got = tf_gru_cell(*(torch.from_numpy(a) for a in (x, h, w_g, b_g, w_c, b_c)))
    np.testing.assert_allclose(got.numpy(), expected, rtol=1e-12, atol=1e-12)
    # torch.nn.GRU's candidate, r * (W_hn h + b_hn), is a different function
    torch_style = np.tanh(x @ w_c[:D] + r * (h @ w_c[D:]) + b_c)
    assert not np.allclose(u * h + (1.0 - u) * torch_style, expected)


def test_official_size_and_initialisation():
    model = CRNN(CRNNConfig(), 54, torch.Generator().manual_seed(0))
    assert parameter_count(CRNNConfig(), 54) == 4_916_790  # docs/protocol.md#c-rnn, H3.6M
    assert sum(p.numel() for p in model.parameters()) == 4_916_790
    assert model.w_g.shape == (1078, 2048) and model.w_c.shape == (1078, 1024)
    assert torch.all(model.b_g == 1.0) and torch.all(model.b_c == 0.0)
    limit = np.sqrt(6.0 / (1078 + 2048))
    assert model.w_g.abs().max() <= limit and model.w_g.abs().max() > 0.99 * limit
    assert sum(p.numel() for p in CRNN(CRNNConfig(), 70).parameters()) == parameter_count(CRNNConfig(), 70)


@torch.no_grad()
def test_teacher_forcing_feeds_the_ground_truth_and_free_running_its_own_output():
    torch.manual_seed(0)
    model = CRNN(SMALL, 4, torch.Generator().manual_seed(1)).double().eval()
    seed, inputs = torch.randn(2, 4, dtype=torch.float64), torch.randn(2, 6, 4, dtype=torch.float64)
    forced = model.rollout(seed, 6, inputs)
    changed = inputs.clone()
    changed[:, 3:] += 1.0
    np.testing.assert_array_equal(model.rollout(seed, 6, changed)[:, :3], forced[:, :3])
    free = model.rollout(seed, 6)
    h = torch.zeros(2, SMALL.hidden, dtype=torch.float64)
    x = seed
    for t in range(6):  # step by step, each output fed back
        x, h = model.step(x, h)
        np.testing.assert_allclose(free[:, t], x)


def test_converging_loss_weights_the_two_passes():
    model = CRNN(SMALL, 4, torch.Generator().manual_seed(2)).double().eval()
    window = torch.randn(3, 10 + 5, 4, dtype=torch.float64)  # 10 observed frames, 5 targets
    seed, target = window[:, 9], window[:, 10:]
    forced = torch.mean((model.rollout(seed, 5, window[:, 9:14]) - target) ** 2)
    free = torch.mean((model.rollout(seed, 5) - target) ** 2)
    l2 = 0.5 * sum((p ** 2).sum() for p in (model.w_1, model.b_1, model.w_2, model.b_2))
    for alpha, beta in ((1.0, 0.1), (0.0, 1.0), (1.0, 0.2)):
        model.config = CRNNConfig(hidden=16, projection=12, fc=8, alpha=alpha, beta=beta)
        assert model.loss(window, 5).item() == pytest.approx((alpha * forced + beta * free + 0.01 * l2).item(), rel=1e-12)
    assert VARIANTS["crnn_sampling_loss"].alpha == 0.0 and VARIANTS["crnn_sampling_loss"].beta == 1.0


def test_dropout_masks_only_in_training_keep_half_and_are_unbiased():
    model = CRNN(SMALL, 4, torch.Generator().manual_seed(3))
    model.eval()
    assert torch.equal(model.draw_keep(50, 6, None), torch.ones(6, 50, SMALL.fc))
    model.train()
    g = torch.Generator().manual_seed(4)
    keep = model.draw_keep(2000, 6, g)
    assert set(keep.unique().tolist()) == {0.0, 2.0}  # keep probability 0.5, inverted
    assert abs(keep.mean().item() - 1.0) < 0.02
    assert not torch.equal(keep, model.draw_keep(2000, 6, g))


@pytest.mark.parametrize("alpha, beta", [(1.0, 0.1), (0.0, 1.0), (1.0, 0.0)])
def test_lockstep_backward_matches_autograd(alpha, beta, same_gradients):
    """The hand-written two-pass rollout: same loss and same gradient of every weight as
    two autograd rollouts with the same dropout masks (float64, training mode)."""
    config = CRNNConfig(hidden=16, projection=12, fc=8, alpha=alpha, beta=beta)
    model = CRNN(config, 5, torch.Generator().manual_seed(5)).double().train()
    with torch.no_grad():  # non-trivial biases, so every bias gradient is exercised
        for p in model.parameters():
            p.add_(0.1 * torch.randn(p.shape, generator=torch.Generator().manual_seed(p.numel()), dtype=p.dtype))
    window = torch.randn(3, 10 + 7, 5, generator=torch.Generator().manual_seed(6), dtype=torch.float64)
    same_gradients(model, lambda: model.loss(window, 7, torch.Generator().manual_seed(7)),
                   lambda: model.loss(window, 7, torch.Generator().manual_seed(7), hand_written=False))


def test_bf16_matmuls_stay_close_to_fp32_and_keep_run_keys(close_in_bf16):
    """crnn_bf16: the same loss and gradients up to bfloat16 rounding (fp32 master weights);
    the new field leaves every fp32 run's key as it was."""
    window = torch.randn(16, 10 + 10, 54, generator=torch.Generator().manual_seed(6))
    close_in_bf16(lambda bf16: CRNN(CRNNConfig(hidden=256, projection=256, fc=128, bf16=bf16), 54,
                                    torch.Generator().manual_seed(5)).train(),
                  lambda model: model.loss(window, 10, torch.Generator().manual_seed(7)))
    plain = RunConfig("h36m", "walking", 10, family="crnn", variant="crnn")
    assert "bf16" not in plain.describe()["model"]
    assert RunConfig("h36m", "walking", 10, family="crnn", variant="crnn_bf16").describe()["model"]["bf16"]


def test_optimizer_and_schedule():
    model = CRNN(SMALL, 4)
    opt, sched = model.configure_optimizer()
    assert isinstance(opt, torch.optim.Adam) and opt.param_groups[0]["lr"] == 5e-5
    for _ in range(10_000):
        opt.step()
        sched.step()
    assert opt.param_groups[0]["lr"] == pytest.approx(5e-5 * 0.95)
    opt, _ = CRNN(VARIANTS["crnn_sgd"], 4).configure_optimizer()
    assert isinstance(opt, torch.optim.SGD)
