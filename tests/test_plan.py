"""The plan: which runs each table trains, at which budget, and which snapshots it keeps."""
import dataclasses

import pytest

from skelrepro.data.manifest import data_id
from skelrepro.plan import NOISE_LEVELS, jobs, noise_std, reading_iterations
from skelrepro.profiles import PROFILES
from skelrepro.runs import RunConfig
from skelrepro.train import train_group, train_runs

AVAIL = {"h36m": ["walking", "eating"], "cmu": ["running"]}
TABLES = ("skelnet", "table3", "table3_budget", "table4", "table4_variance")


@pytest.mark.parametrize("name", PROFILES)
def test_every_budget_that_reads_a_shared_run_is_kept(name):
    """The "full" row of Table 3 and Table 4's clean column are the headline runs: whichever
    job trains a run furthest must keep a snapshot at every other job's budget for it."""
    planned = jobs(TABLES, AVAIL, PROFILES[name])
    furthest: dict[RunConfig, tuple[int, set[int]]] = {}
    for job in planned:
        for run in job.runs:
            if job.iterations > furthest.get(run, (0, set()))[0]:
                furthest[run] = (job.iterations, set(job.snapshots) | {job.iterations})
    for job in planned:
        for run in job.runs:
            assert job.iterations in furthest[run][1], (name, job.table, run)


def test_noise_readings():
    profile = PROFILES["cpu"]
    assert [noise_std(v, "std") for v in NOISE_LEVELS] == list(NOISE_LEVELS)
    assert noise_std(0.25, "variance") == pytest.approx(0.5)
    assert reading_iterations(profile, "std") == profile.study_iterations
    assert reading_iterations(profile, "variance") == profile.second_reading_iterations
    (std,), (var,) = (jobs((t,), AVAIL, profile) for t in ("table4", "table4_variance"))
    assert {r.noise_std for r in var.runs} - {r.noise_std for r in std.runs} == {
        noise_std(v, "variance") for v in NOISE_LEVELS}


def test_a_zero_budget_is_refused():
    broken = dataclasses.replace(PROFILES["cpu"], second_reading_iterations=0)
    with pytest.raises(ValueError, match="budget must be positive"):
        jobs(("table4_variance",), AVAIL, broken)


def test_a_snapshot_that_was_not_kept_is_an_error(synthetic_root, tmp_path):
    did = data_id(synthetic_root)
    run = RunConfig("h36m", "walking", 10)
    train_group([run], synthetic_root, did, 6, cache=tmp_path, progress=False)
    with pytest.raises(ValueError, match="without keeping a snapshot at 4"):
        train_runs([run], synthetic_root, did, 4, cache=tmp_path, progress=False)
