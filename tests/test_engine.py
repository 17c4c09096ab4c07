"""The generic engine: any family's run trains, checkpoints with its optimizer, resumes
bit-exactly, and is evaluated through the same Predictor seam as SkelNet."""
from __future__ import annotations

import dataclasses

import pytest
import torch

from skelrepro import experiments as ex
from skelrepro.checkpoints import resume_iteration
from skelrepro.data.manifest import data_id
from skelrepro.engine import train_run
from skelrepro.runs import RunConfig, TrainConfig, run_seed, snapshot_path
from skelrepro.train import train_runs

CRNN_RUN = RunConfig("h36m", "walking", 10, family="crnn", variant="crnn")


def _state(run, did, it, cache):
    return torch.load(snapshot_path(run, did, it, cache))["state"]


def test_a_killed_crnn_run_resumes_to_the_same_weights(synthetic_root, tmp_path):
    did = data_id(synthetic_root)
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    train_run(CRNN_RUN, synthetic_root, did, 6, cache=whole, checkpoint_every=2, progress=False)
    train_run(CRNN_RUN, synthetic_root, did, 6, cache=killed, checkpoint_every=2, stop_after=3,
              progress=False)
    assert resume_iteration(CRNN_RUN, did, killed) == 2  # iteration 3 was lost with the kill
    train_run(CRNN_RUN, synthetic_root, did, 6, cache=killed, checkpoint_every=2, progress=False)
    a, b = _state(CRNN_RUN, did, 6, whole), _state(CRNN_RUN, did, 6, killed)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    ck = torch.load(killed / "runs" / CRNN_RUN.key(did) / "checkpoint.pt", weights_only=False)
    assert ck["optimizer"]["state"] and ck["schedule"]["last_epoch"] == 6  # Adam's moments kept
    init = ex.engine.build(CRNN_RUN, torch.Generator().manual_seed(run_seed(CRNN_RUN, did, 2)))
    assert not torch.equal(a["w_g"], init.w_g)  # it trained


def test_engine_runs_share_the_pool_and_the_predictor_seam(synthetic_root, tmp_path, monkeypatch):
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache"))
    did = data_id(synthetic_root)
    skel = RunConfig("h36m", "walking", 10)
    train_runs([CRNN_RUN, skel], synthetic_root, did, 3, progress=False)
    evals = ex.evaluate_runs([CRNN_RUN, skel], synthetic_root, ex.available(synthetic_root), 3, "srnn8")
    crnn_ev, skel_ev = evals[(CRNN_RUN, "walking")], evals[(skel, "walking")]
    assert crnn_ev.pred.shape == skel_ev.pred.shape == (8, 10, 99)
    assert (crnn_ev.pred != skel_ev.pred).any()
    # the C-RNN sees only the seed: the other observed frames do not change its prediction
    predict = ex.run_predictor(CRNN_RUN, did, 3)
    obs = torch.randn(2, 50, 54, dtype=torch.float64).numpy()
    changed = obs.copy()
    changed[:, :-1] += 1.0
    assert (predict(obs, 10) == predict(changed, 10)).all()


def test_family_enters_the_key_and_variants_are_checked():
    assert CRNN_RUN.key("d") != dataclasses.replace(CRNN_RUN, family="skelnet", variant="skelnet").key("d")
    with pytest.raises(ValueError, match="unknown crnn variant 'skelnet'"):
        RunConfig("h36m", "walking", 10, family="crnn").model
    with pytest.raises(ValueError, match="unknown model family"):
        RunConfig("h36m", "walking", 10, family="rrnn").model
    with pytest.raises(ValueError, match="noise"):
        train_run(dataclasses.replace(CRNN_RUN, noise_std=0.1), ".", "d", 1)
    with pytest.raises(ValueError, match="sets only batch_size"):  # SkelNet's SGD would be ignored
        train_run(dataclasses.replace(CRNN_RUN, train=TrainConfig(lr=0.5)), ".", "d", 1)
