"""The accelerator path, checked on the CPU: ``--device`` reaches every family's training,
batches gathered on the device are the host's, and the GPU scripts run end to end at a
tiny budget. Tests that need CUDA skip without it."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from skelrepro.data.manifest import data_id
from skelrepro.training.runs import RunConfig, load_for_run, snapshot_path
from skelrepro.training.sampler import TrainSampler
from skelrepro.training.loop import TrainRequest
from skelrepro.training.scheduler import plan_groups, train_runs

REPO = Path(__file__).resolve().parents[1]
# one run of each loop, with input noise (added on the device in the device path)
RUNS = [RunConfig("h36m", "walking", 10, noise_std=0.3),
        RunConfig("h36m", "walking", 10, family="crnn", variant="crnn", noise_std=0.3),
        RunConfig("h36m", "all", 25, family="css", variant="css", stats="pooled")]


def test_batches_gathered_on_a_device_are_the_hosts(synthetic_root):
    run = RUNS[0]
    a, b = (TrainSampler(load_for_run(run, synthetic_root), "walking", 10, seed=7) for _ in range(2))
    for _ in range(3):
        host, acts = a.labelled_batch(16)
        there, acts_there = b.labelled_batch_on(16, "cpu")
        assert there.dtype == torch.float64 and torch.equal(there, torch.as_tensor(host))
        assert acts == acts_there


@pytest.mark.slow
def test_the_device_path_trains_every_loop_to_the_same_weights(synthetic_root, tmp_path):
    """"cpu:0" takes the accelerator branches (device-side batches and noise) on the CPU."""
    did = data_id(synthetic_root)
    for device in ("cpu", "cpu:0"):
        train_runs(RUNS, TrainRequest(synthetic_root, did, 3, cache=tmp_path / device, device=device, progress=False))
    for run in RUNS:
        a, b = (torch.load(snapshot_path(run, did, 3, tmp_path / d))["state"] for d in ("cpu", "cpu:0"))
        assert all(torch.equal(a[k], b[k]) for k in a), run.label()


def test_on_an_accelerator_every_run_of_a_shape_is_one_stack():
    runs = [RunConfig("h36m", a, 25, noise_std=s) for a in ("walking", "eating", "smoking")
            for s in (0.0, 0.1)] + [RunConfig("h36m", "walking", 25, variant="no_branches")]
    assert sorted(len(g) for g in plan_groups(runs, 2, device="cuda")) == [1, 6]
    assert len(plan_groups(runs, 2)) > 2  # on the CPU the big stack is split over the workers


@pytest.mark.slow
def test_gpu_check_runs_end_to_end_on_the_cpu():
    out = subprocess.run([sys.executable, "benchmarks/gpu_check.py", "--device", "cpu", "--iterations", "2"],
                         cwd=REPO, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "largest |difference| 0.00e+00 rad" in out.stdout
    assert all(f in out.stdout for f in ("skelnet", "crnn", "rrnn", "css", "merging"))


@pytest.mark.slow
def test_the_paper_budget_studies_run_end_to_end_at_a_tiny_budget(synthetic_root, tmp_path):
    out = subprocess.run([sys.executable, "scripts/paper_studies.py", "--data", str(synthetic_root),
                          "--out", str(tmp_path / "out"), "--device", "cpu", "--iterations", "2",
                          "--protocols", "srnn8"], cwd=REPO, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    tables = tmp_path / "out" / "tables"
    for name in ("table3", "table3_claims", "table4"):
        assert (tables / f"{name}.csv").is_file(), name
        provenance = json.loads((tables / f"{name}.provenance.json").read_text())
        assert provenance["device"] == "cpu (no accelerator)" and provenance["iterations"] == 2


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_a_cuda_run_trains_what_the_cpu_trains(synthetic_root, tmp_path):
    did = data_id(synthetic_root)
    for device in ("cpu", "cuda"):
        train_runs(RUNS[:2], TrainRequest(synthetic_root, did, 5, cache=tmp_path / device, device=device, progress=False))
    for run in RUNS[:2]:
        a, b = (torch.load(snapshot_path(run, did, 5, tmp_path / d), map_location="cpu")["state"]
                for d in ("cpu", "cuda"))
        for k in a:
            torch.testing.assert_close(b[k], a[k], rtol=1e-3, atol=1e-4)
