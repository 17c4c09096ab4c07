"""The same plan through a real Dask cluster (two worker processes on 127.0.0.1) as
through the local pool: byte-identical weights and tables, and a worker killed mid-run
loses no work."""
from __future__ import annotations

import os
import signal
import threading
import time

import pytest
import torch

from skelrepro.data.manifest import data_id
from skelrepro.experiments.evaldata import available, evaluate_runs
from skelrepro.reporting.tables import summary_rows, with_aggregates
from skelrepro.training.checkpoints import checkpoint_path, resume_iteration
from skelrepro.training.executors import DaskCluster, LocalPool
from skelrepro.training.runs import RunConfig, snapshot_path
from skelrepro.training.loop import TrainRequest
from skelrepro.training.scheduler import train_runs

distributed = pytest.importorskip("distributed", reason="the cluster extra is not installed")

pytestmark = pytest.mark.slow

# three tasks: two SkelNet shapes (stacked groups of their own) and one run that trains alone
RUNS = [RunConfig("h36m", "walking", 10), RunConfig("h36m", "eating", 10, variant="no_branches"),
        RunConfig("h36m", "walking", 10, family="crnn", variant="crnn")]


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  worker_dashboard_address=None) as c:
        yield c


def _tables(cache, root, monkeypatch) -> str:
    monkeypatch.setenv("SKELREPRO_CACHE", str(cache))
    avail, rows = available(root), []
    for (run, action), ev in evaluate_runs(RUNS, root, avail, 6, "srnn8").items():
        rows += summary_rows(run.dataset, "srnn8", run.label(), action, ev.summary(), run.t_out,
                             len(ev.windows), ("MoF10",))
    return with_aggregates(rows).to_csv(index=False)


def test_a_dask_cluster_trains_the_plan_to_the_local_pools_bytes(cluster, synthetic_root, tmp_path, monkeypatch):
    did = data_id(synthetic_root)
    local, dask = tmp_path / "local", tmp_path / "dask"
    start = time.perf_counter()
    train_runs(RUNS, TrainRequest(synthetic_root, did, 6, (3,), cache=local, progress=False), executor=LocalPool(2))
    local_s = time.perf_counter() - start
    start = time.perf_counter()
    train_runs(RUNS, TrainRequest(synthetic_root, did, 6, (3,), cache=dask, progress=False),
               executor=DaskCluster(cluster.scheduler_address))
    dask_s = time.perf_counter() - start
    print(f"local pool {local_s:.1f} s, Dask cluster {dask_s:.1f} s")
    for run in RUNS:
        for name in ("it000003.pt", "it000006.pt", "checkpoint.pt"):
            a = (local / "runs" / run.key(did) / name).read_bytes()
            b = (dask / "runs" / run.key(did) / name).read_bytes()
            assert a == b, (run.label(), name)
    assert _tables(local, synthetic_root, monkeypatch) == _tables(dask, synthetic_root, monkeypatch)


KILLED_RUN = 150  # iterations: the kill comes after the second checkpoint (40), well before the end


def test_a_worker_killed_mid_run_loses_no_work(cluster, synthetic_root, tmp_path):
    """A stacked group of two runs (one task); its worker is killed after a checkpoint: the
    task moves to the other worker and both runs end with the uninterrupted runs' weights."""
    did = data_id(synthetic_root)
    runs = [RunConfig("h36m", a, 10, variant="long_prior") for a in ("smoking", "walking")]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    train_runs(runs, TrainRequest(synthetic_root, did, KILLED_RUN, cache=whole, progress=False, checkpoint_every=20))
    with distributed.Client(cluster.scheduler_address) as client:
        pids = client.run(os.getpid)
        errors = []
        trainer = threading.Thread(target=lambda: _train_catching(errors, runs, synthetic_root, did, killed, cluster))
        trainer.start()
        deadline = time.monotonic() + 120
        while min(resume_iteration(r, did, killed) for r in runs) < 40:  # a checkpoint or two
            assert time.monotonic() < deadline and trainer.is_alive(), errors
            time.sleep(0.05)
        held = next(a for a, keys in client.processing().items() if keys)
        at_kill = min(resume_iteration(r, did, killed) for r in runs)
        os.kill(pids[held], signal.SIGKILL)
        trainer.join(180)
    assert not errors and not trainer.is_alive()
    assert 40 <= at_kill < KILLED_RUN
    for run in runs:
        assert not checkpoint_path(run, did, killed).with_suffix(".pt.damaged").exists()
        a, b = (torch.load(snapshot_path(run, did, KILLED_RUN, c))["state"] for c in (whole, killed))
        assert all(torch.equal(a[k], b[k]) for k in a), run.label()


def _train_catching(errors, runs, root, did, cache, cluster):
    try:
        train_runs(runs, TrainRequest(root, did, KILLED_RUN, cache=cache, progress=False, checkpoint_every=20),
                   executor=DaskCluster(cluster.scheduler_address))
    except Exception as exc:  # surfaces in the test's assertion
        errors.append(exc)
