"""The generic engine: any family's run trains, checkpoints with its optimizer, resumes
bit-exactly, and is evaluated through the same Predictor seam as SkelNet."""
from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest
import torch

from skelrepro.data.io import DataError
from skelrepro.data.manifest import data_id
from skelrepro.experiments import evaldata as ex
from skelrepro.models import crnn
from skelrepro.models.rrnn import RRNN
from skelrepro.training import snapshots
from skelrepro.training.checkpoints import resume_iteration
from skelrepro.training.loop import TrainRequest, train
from skelrepro.training.runs import (RunConfig, Upstream, load_for_run, run_seed,
                                     snapshot_path)
from skelrepro.training.sampler import TrainSampler
from skelrepro.training.scheduler import train_runs

CRNN_RUN = RunConfig("h36m", "walking", 10, family="crnn", variant="crnn")
CRNN_NARROW = dict(hidden=64, projection=64, fc=32)


def _state(run, did, it, cache):
    return torch.load(snapshot_path(run, did, it, cache))["state"]


def test_a_killed_crnn_run_resumes_to_the_same_weights(synthetic_root, tmp_path, monkeypatch):
    # the same cell and loss, narrowed (the 1024-unit GRU's iterations dominated the time)
    monkeypatch.setitem(crnn.VARIANTS, "crnn", dataclasses.replace(crnn.VARIANTS["crnn"], **CRNN_NARROW))
    did = data_id(synthetic_root)
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    train([CRNN_RUN], TrainRequest(synthetic_root, did, 6, cache=whole, checkpoint_every=2, progress=False))
    train([CRNN_RUN], TrainRequest(synthetic_root, did, 6, cache=killed, checkpoint_every=2, stop_after=3,
              progress=False))
    assert resume_iteration(CRNN_RUN, did, killed) == 2  # iteration 3 was lost with the kill
    train([CRNN_RUN], TrainRequest(synthetic_root, did, 6, cache=killed, checkpoint_every=2, progress=False))
    a, b = _state(CRNN_RUN, did, 6, whole), _state(CRNN_RUN, did, 6, killed)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    ck = torch.load(killed / "runs" / CRNN_RUN.key(did) / "checkpoint.pt", weights_only=False)
    assert ck["optimizer"]["state"] and ck["schedule"]["last_epoch"] == 6  # Adam's moments kept
    log = pd.read_csv(whole / "runs" / CRNN_RUN.key(did) / "log.csv")
    assert list(log.columns) == ["iteration", "loss", "mse_forced", "mse_free"]  # both terms logged
    assert (log.loss > 0.1 * log.mse_free + log.mse_forced).all()  # plus the L2 term
    init = snapshots.build(CRNN_RUN, did, generators=[torch.Generator().manual_seed(run_seed(CRNN_RUN, did, 2))])
    assert not torch.equal(a["w_g"], init.w_g)  # it trained


def test_a_slow_run_checkpoints_on_wall_time_too(synthetic_root, tmp_path, monkeypatch):
    # checkpoint_seconds=0 stands for iterations slower than the bound (CSS's ~2 s)
    monkeypatch.setitem(crnn.VARIANTS, "crnn", dataclasses.replace(crnn.VARIANTS["crnn"], **CRNN_NARROW))
    did = data_id(synthetic_root)
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    train([CRNN_RUN], TrainRequest(synthetic_root, did, 4, cache=whole, progress=False))
    train([CRNN_RUN], TrainRequest(synthetic_root, did, 4, cache=killed, checkpoint_seconds=0.0, stop_after=3,
              progress=False))
    assert resume_iteration(CRNN_RUN, did, killed) == 3  # nothing lost with the kill
    train([CRNN_RUN], TrainRequest(synthetic_root, did, 4, cache=killed, progress=False))
    a, b = _state(CRNN_RUN, did, 4, whole), _state(CRNN_RUN, did, 4, killed)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_engine_runs_share_the_pool_and_the_predictor_seam(synthetic_root, tmp_path, monkeypatch):
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache"))
    did = data_id(synthetic_root)
    skel = RunConfig("h36m", "walking", 10)
    train_runs([CRNN_RUN, skel], TrainRequest(synthetic_root, did, 3, progress=False))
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
        RunConfig("h36m", "walking", 10, family="nosuch").model
    with pytest.raises(ValueError, match="its config has no field 'momentum'"):  # not silently ignored
        train([dataclasses.replace(CRNN_RUN, changes=(("momentum", 0.9),))], TrainRequest(".", "d", 1))
    # a change to a field its config has is this run's own: a model and a key of its own
    faster = dataclasses.replace(CRNN_RUN, changes=(("lr", 1e-4),))
    assert faster.model.lr == 1e-4 and faster.key("d") != CRNN_RUN.key("d")
    both = dataclasses.replace(CRNN_RUN, changes=(("lr", 1e-4), ("l2", 0.0)))
    assert both == dataclasses.replace(CRNN_RUN, changes=(("l2", 0.0), ("lr", 1e-4)))  # one spelling


def _merging_run(iteration: int, variant: str = "merging", t_out: int = 10) -> RunConfig:
    spatial = RunConfig("h36m", "walking", t_out, variant="long_prior")
    temporal = dataclasses.replace(CRNN_RUN, t_out=t_out)
    return RunConfig("h36m", "walking", t_out, family="merging", variant=variant,
                     upstream=(Upstream(spatial, iteration), Upstream(temporal, iteration)))


@pytest.mark.slow
@pytest.mark.parametrize("t_out", [10, 25])  # short-term (the cpu profile's) and long-term
def test_merging_trains_on_its_frozen_upstream_snapshots(synthetic_root, tmp_path, monkeypatch, t_out):
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache"))
    did = data_id(synthetic_root)
    merging = _merging_run(3, t_out=t_out)
    with pytest.raises(DataError, match="no snapshot of long_prior h36m/walking"):
        train([merging], TrainRequest(synthetic_root, did, 4, progress=False))
    train_runs([u.run for u in merging.upstream], TrainRequest(synthetic_root, did, 3, progress=False))
    before = {k: v.clone() for k, v in snapshots.load_snapshot(merging.upstream[1].run, did, 3).state_dict().items()}
    train([merging], TrainRequest(synthetic_root, did, 4, progress=False))
    model = snapshots.load_snapshot(merging, did, 4)
    assert set(model.state_dict()) == {"weights", *(f"layers.{i}.{p}" for i in range(6) for p in ("weight", "bias"))}
    assert not torch.equal(model.weights, torch.tensor([0.5, 0.5]))  # it trained
    after = snapshots.load_snapshot(merging.upstream[1].run, did, 3).state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)  # the upstream stayed frozen
    # the merged prediction is the network applied to the two upstream predictions
    obs = torch.randn(2, 50, 54)
    p_s, p_t = (snapshots.forecast(snapshots.load_snapshot(u.run, did, 3))(obs, t_out) for u in merging.upstream)
    with torch.no_grad():
        merged = ex.run_predictor(merging, did, 4)(obs.double().numpy(), t_out)
        assert merged.shape == (2, t_out, 54)
        np.testing.assert_allclose(merged, model(p_s, p_t).double().numpy(), rtol=1e-6)


def test_upstream_runs_and_their_iterations_enter_the_key():
    assert _merging_run(3).key("d") != _merging_run(4).key("d")
    other = dataclasses.replace(_merging_run(3), upstream=_merging_run(3).upstream[:1])
    with pytest.raises(ValueError, match="merges skelnet, crnn models; its upstream runs are skelnet"):
        snapshots.build(other, "d")
    spatial, temporal = _merging_run(3).upstream
    elsewhere = dataclasses.replace(_merging_run(3), upstream=(
        spatial, Upstream(dataclasses.replace(temporal.run, action="eating"), 3)))
    with pytest.raises(ValueError, match="differs in action"):
        snapshots.build(elsewhere, "d")
    assert "on long_prior@3 + crnn@3" in _merging_run(3).label()


@pytest.mark.slow
def test_pool_workers_end_when_their_parent_is_killed(tmp_path):
    """A killed ``train`` leaves no worker training on: the pool's initializer watches."""
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import os, sys, time
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import get_context
        from skelrepro.training.executors import watch_parent
        if __name__ == "__main__":
            pool = ProcessPoolExecutor(1, mp_context=get_context("spawn"),
                                       initializer=watch_parent, initargs=(os.getpid(), 0.1))
            print(pool.submit(os.getpid).result(), flush=True)
            pool.submit(time.sleep, 60)
            time.sleep(60)
    """))
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    worker = int(parent.stdout.readline())
    os.kill(worker, 0)  # alive
    parent.kill()
    parent.wait()
    deadline = time.time() + 10
    while time.time() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(worker, signal.SIGKILL)
    pytest.fail(f"pool worker {worker} outlived its killed parent")


def test_an_rrnn_run_trains_and_predicts_through_the_seam(synthetic_root, tmp_path, monkeypatch):
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache"))
    did = data_id(synthetic_root)
    run = RunConfig("h36m", "walking", 10, family="rrnn", variant="rrnn")
    train([run], TrainRequest(synthetic_root, did, 2, progress=False))
    obs = np.random.default_rng(0).normal(size=(3, 50, 54))
    pred = ex.run_predictor(run, did, 2)(obs, 10)
    assert pred.shape == (3, 10, 54) and np.isfinite(pred).all()
    changed = obs.copy()
    changed[:, 0] += 1.0  # the encoder reads the first observed frame too
    assert not np.allclose(ex.run_predictor(run, did, 2)(changed, 10), pred)


def test_engine_runs_train_on_noisy_observed_frames_and_clean_targets(synthetic_root, tmp_path, monkeypatch):
    """Table 4's noise for every engine family: the observed frames of each training window
    get N(0, std) from the run's own stream (checkpointed), the targets stay clean."""
    did = data_id(synthetic_root)
    run = RunConfig("h36m", "walking", 10, family="rrnn", variant="rrnn", noise_std=0.5)
    seen = []
    loss = RRNN.loss
    monkeypatch.setattr(RRNN, "loss", lambda self, w, *a, **k: (seen.append(w.clone()), loss(self, w, *a, **k))[1])
    train([run], TrainRequest(synthetic_root, did, 2, cache=tmp_path / "whole", progress=False))
    sampler = TrainSampler(load_for_run(run, synthetic_root), "walking", 10, seed=run_seed(run, did, 0))
    for batch in seen:
        clean = torch.as_tensor(sampler.batch(16), dtype=torch.float32)
        assert torch.equal(batch[:, 50:], clean[:, 50:])  # targets clean
        assert 0.4 < (batch[:, :50] - clean[:, :50]).std() < 0.6  # observed frames noisy
    train([run], TrainRequest(synthetic_root, did, 2, cache=tmp_path / "killed", checkpoint_every=1, stop_after=1, progress=False))
    train([run], TrainRequest(synthetic_root, did, 2, cache=tmp_path / "killed", checkpoint_every=1, progress=False))
    a, b = _state(run, did, 2, tmp_path / "whole"), _state(run, did, 2, tmp_path / "killed")
    assert all(torch.equal(a[k], b[k]) for k in a)  # the noise stream resumes too
    merging = dataclasses.replace(_merging_run(1), noise_std=0.1)
    with pytest.raises(ValueError, match="frozen predictions"):
        train([merging], TrainRequest(synthetic_root, did, 1, cache=tmp_path / "m", progress=False))
