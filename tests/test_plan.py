"""The plan: which runs each table trains, at which budget, and which snapshots it keeps."""
import dataclasses
from pathlib import Path

import pandas as pd
import pytest

from skelrepro.data.manifest import data_id
from skelrepro.analysis import cmu_gap
from skelrepro.experiments.context import context
from skelrepro.experiments.plan import (CMU_GAP, CMU_GAP_COMBINED, CMU_GAP_PER_ACTION,
                                        CMU_GAP_REFERENCE, COMBINED, COMBINED_CHANGES,
                                        COMBINED_PER_ACTION, COMBINED_PER_ACTION_STATS,
                                        NOISE_LEVELS, TABLES, baseline_noise_runs, baseline_runs,
                                        cmu_gap_runs, jobs, noise_std, reading_iterations,
                                        skeltnet_runs)
from skelrepro.experiments.profiles import PROFILES, get_profile
from skelrepro.training.runs import RunConfig
from skelrepro.training.scheduler import train_runs
from skelrepro.training.loop import TrainRequest, train

AVAIL = {"h36m": ["walking", "eating"], "cmu": ["running"]}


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
    train([run], TrainRequest(synthetic_root, did, 6, cache=tmp_path, progress=False))
    with pytest.raises(ValueError, match="without keeping a snapshot at 4"):
        train_runs([run], TrainRequest(synthetic_root, did, 4, cache=tmp_path, progress=False))


def test_cmu_gap_runs_hold_validation_out_and_change_one_thing_each():
    gap = cmu_gap_runs(AVAIL, get_profile("smoke"), per_action=("running",))
    assert list(gap) == [*CMU_GAP, *CMU_GAP_PER_ACTION, COMBINED, COMBINED_PER_ACTION]
    runs = [r for rs in gap.values() for r in rs]
    assert all(r.holdout and r.dataset == "cmu" and r.t_out == 25 for r in runs)
    assert len({r.key("d") for r in runs}) == len(runs)  # no two configurations share a run
    reference = gap[CMU_GAP_REFERENCE][0]
    for label, fields in CMU_GAP.items():
        assert gap[label] == [dataclasses.replace(reference, **fields)], label
    assert [r.action for r in gap["per action"]] == ["running"]
    # the second round: every supported change at once, pooled and per action (pooled stats)
    (together,) = gap[COMBINED]
    assert together == dataclasses.replace(reference, **CMU_GAP_COMBINED)
    assert together.variant == "no_final_act" and dict(together.changes) == {"lr": 0.02, "l2": 0.0001}
    # ... the first-round changes it names (the verdicts' check reads those labels)
    assert set(COMBINED_CHANGES) <= set(CMU_GAP) and CMU_GAP_PER_ACTION[COMBINED_PER_ACTION_STATS] == "pooled"
    assert [(r.action, r.stats, r.variant, r.train) for r in gap[COMBINED_PER_ACTION]] == [
        ("running", "pooled", together.variant, together.train)]
    assert cmu_gap_runs({"h36m": ["walking"]}, get_profile("smoke"), ()) == {}
    (job,) = jobs(("cmu_gap",), AVAIL, PROFILES["cpu"], ("running",))
    assert set(job.runs) == set(runs) and job.iterations == PROFILES["cpu"].gap_iterations


def test_the_second_round_is_checked_against_this_runs_first_round():
    def verdicts(lost=(), drop=()):
        return pd.DataFrame([{"configuration": c, "val. gain": -0.01 if c in lost else 0.1,
                              "ci low": -0.02 if c in lost else 0.05, "ci high": 0.0 if c in lost else 0.15,
                              "verdict": "no difference the validation windows can show" if c in lost else "helps"}
                             for c in (*CMU_GAP, *CMU_GAP_PER_ACTION) if c != CMU_GAP_REFERENCE and c not in drop])
    text = cmu_gap.second_round_text(verdicts())
    assert text.endswith("Every measured one still helps.")
    assert all(f"*{c}*: helps" in text for c in (*COMBINED_CHANGES, COMBINED_PER_ACTION_STATS))
    text = cmu_gap.second_round_text(verdicts(lost=("L2 weight 0.0001",)))
    assert "*L2 weight 0.0001*: no difference the validation windows can show (-0.010 [-0.020, +0.000])" in text
    assert "1 of the 4 no longer helps, so read the second round's rows as a fixed configuration" in text
    text = cmu_gap.second_round_text(verdicts(lost=COMBINED_CHANGES[:2], drop=(COMBINED_PER_ACTION_STATS,)))
    assert f"Not measured here: *{COMBINED_PER_ACTION_STATS}*." in text and "2 of the 4 no longer help," in text
    text = cmu_gap.second_round_text(verdicts(drop=(COMBINED_PER_ACTION_STATS,)))
    assert text.endswith("Every measured one still helps; the others cannot be checked here.")


def test_the_cmu_gap_chooses_on_validation_only():

    rows = []
    for label, val, test in (("headline regime", [1.0, 0.9, 0.95], [0.5, 0.4, 0.3]),
                             ("speed augmentation (rows at rates 1, 2, 3)", [1.0, 0.8, 0.85], [0.9, 0.9, 0.9])):
        for it, v, t in zip((10, 20, 30), val, test):
            rows += [{"label": label, "split": "val", "iteration": it, "action": "average", "value": v},
                     {"label": label, "split": "train", "iteration": it, "action": "average", "value": t}]
    rows.append({"label": cmu_gap.ZV, "split": "val", "iteration": None, "action": "average", "value": 0.1})
    curve = pd.DataFrame(rows)
    assert cmu_gap.best_iterations(curve) == {"headline regime": 20,
                                              "speed augmentation (rows at rates 1, 2, 3)": 20}
    picked = cmu_gap.choice(curve)  # neither the training windows nor zero-velocity decide
    assert (picked["label"], picked["iteration"], picked["value"]) == (
        "speed augmentation (rows at rates 1, 2, 3)", 20, 0.8)
    assert (picked["reference_iteration"], picked["reference_value"]) == (20, 0.9)


@pytest.mark.parametrize("name", PROFILES)
def test_skeltnet_merges_snapshots_that_earlier_jobs_keep(name):
    profile = PROFILES[name]
    planned = jobs(("skeltnet",), AVAIL, profile)
    kept = {}
    for i, job in enumerate(planned):
        for run in job.runs:
            for up in run.upstream:  # trained by an earlier job, to a kept snapshot
                assert kept.get(up.run, (len(planned), set()))[0] < i, (name, run.label())
                assert up.iteration in kept[up.run][1]
        for run in job.runs:
            kept[run] = (i, set(job.snapshots) | {job.iterations})
    runs = skeltnet_runs(AVAIL, profile)
    t = profile.skeltnet_horizons[0]
    full, without_t = runs[("Skel-TNet", "h36m", "walking", t)], runs[("w/o T", "h36m", "walking", t)]
    assert [u.run for u in full.upstream] == [runs[("spatial", "h36m", "walking", t)], runs[("C-RNN", "h36m", "walking", t)]]
    assert [u.iteration for u in full.upstream] == [profile.budget("skelnet"), profile.budget("crnn")]
    # Table 5's SkelNet row is Table 1(b)'s model at Table 1(b)'s budget, not an earlier
    # snapshot of it
    headline = RunConfig("h36m", "walking", t)
    budget = lambda table: {j.iterations for j in jobs((table,), AVAIL, profile) if headline in j.runs}  # noqa: E731
    assert budget("skeltnet") == budget("skelnet") == {profile.iterations}
    assert without_t.upstream == full.upstream[:1]
    assert runs[("official flattening", "h36m", "walking", t)].upstream == full.upstream
    # Table 5's SkelNet row is the headline run of Table 1(b): one run in the cache
    assert runs[("SkelNet", "h36m", "walking", t)] == RunConfig("h36m", "walking", t)
    assert runs[("spatial", "cmu", "all", t)].stats == "pooled"


@pytest.mark.parametrize("name", PROFILES)
def test_baselines_train_as_their_papers_did(name):
    profile = PROFILES[name]
    runs = baseline_runs(AVAIL, profile)
    rrnn = {k: r for k, r in runs.items() if k[0] == "RRNN"}
    # RRNN "Residual (SA)": one model per H3.6M action and horizon, SkelNet's H3.6M regime
    assert set(rrnn) == {("RRNN", "h36m", a, t) for a in AVAIL["h36m"] for t in profile.rrnn_horizons}
    assert all(r.stats == "per_action" and r.t_out == k[3] and r.family == "rrnn" for k, r in rrnn.items())
    # CSS: one 25-frame model per dataset on every action, read at both horizons
    css = {k: r for k, r in runs.items() if k[0] == "CSS"}
    assert {(k[1], k[2], k[3]) for k in css} == {(d, a, t) for d, acts in AVAIL.items() for a in acts for t in (10, 25)}
    assert {r for r in css.values()} == {RunConfig(d, "all", 25, stats="pooled", family="css", variant="css")
                                        for d in AVAIL}
    planned = {j.runs[0].family: j for j in jobs(("baselines",), AVAIL, profile)}
    assert {f: j.iterations for f, j in planned.items()} == {"rrnn": profile.budget("rrnn"),
                                                             "css": profile.budget("css")}
    assert len(planned["css"].runs) == 2  # one run behind every CSS row of a dataset


@pytest.mark.parametrize("name", PROFILES)
def test_table4_baselines_train_with_the_noise_they_are_tested_with(name):
    profile = dataclasses.replace(PROFILES[name], noise_baselines=("RRNN", "CSS"))
    runs = baseline_noise_runs(AVAIL, profile)
    levels = (0.0, *NOISE_LEVELS)
    assert {k for k in runs if k[0] == "RRNN"} == {("RRNN", "h36m", a, lv) for a in AVAIL["h36m"] for lv in levels}
    assert {k[:3] for k in runs if k[0] == "CSS"} == {("CSS", d, a) for d, acts in AVAIL.items() for a in acts}
    assert all(r.t_out == 25 and r.noise_std == noise_std(k[3], "std") for k, r in runs.items())
    # level 0 is the clean model: CSS's is the run behind its Table 1 rows
    clean_css = {r for k, r in runs.items() if k[0] == "CSS" and k[3] == 0.0}
    assert clean_css == {r for k, r in baseline_runs(AVAIL, profile).items() if k[0] == "CSS"}
    planned = {j.runs[0].family: j for j in jobs(("table4_baselines",), AVAIL, profile)}
    assert len(planned["css"].runs) == len(AVAIL) * len(levels)
    assert {f: j.iterations for f, j in planned.items()} == {"rrnn": profile.budget("rrnn"),
                                                             "css": profile.budget("css")}
    css_only = dataclasses.replace(profile, noise_baselines=("CSS",))
    assert {k[0] for k in baseline_noise_runs(AVAIL, css_only)} == {"CSS"}


@pytest.mark.parametrize("name", PROFILES)
def test_every_family_curve_holds_out_validation(name):
    profile = PROFILES[name]
    for job in jobs(("crnn_curve", "rrnn_curve", "css_curve"), AVAIL, profile):
        (run,) = job.runs
        curve = profile.curves[run.family]
        assert run.holdout and (job.iterations, job.snapshots) == (curve.iterations, curve.snapshots)
    assert not jobs(("rrnn_curve",), {"cmu": ["running"]}, profile)  # walking is not evaluable
    for family, curve in profile.curves.items():  # each curve is read at its family's budget
        assert profile.budget(family) in (*curve.snapshots, curve.iterations), (name, family)


# The cpu plan on our copy of the data (manifest-3345be40c2967b32): every job's runs as
# their cache keys, with the job's budget and snapshots (tests/cpu_plan_keys.txt). The run
# cache and the results store hold these runs; a change that moves a key orphans them
# (hours of training), so it must be deliberate: remove the moved lines then. A new job or
# run adds lines and breaks nothing.
CPU_PLAN_DATA_ID = "manifest-3345be40c2967b32"
CPU_PLAN_KEYS = Path(__file__).with_name("cpu_plan_keys.txt")


@pytest.mark.realdata
def test_the_cpu_plan_keeps_the_cache_keys_of_the_cached_runs(real_root):
    did = data_id(real_root)
    if did != CPU_PLAN_DATA_ID:
        pytest.skip(f"the keys are of {CPU_PLAN_DATA_ID}; {real_root} is {did}")
    ctx = context("cpu", str(real_root))  # writes nothing
    plan = {f"{j.table} {r.key(did)} {j.iterations} {','.join(map(str, j.snapshots)) or '-'}"
            for j in jobs(TABLES, ctx.avail, ctx.profile, ctx.own) for r in j.runs}
    pinned = [line for line in CPU_PLAN_KEYS.read_text().splitlines() if not line.startswith("#")]
    assert len(pinned) == 472
    lost = [line for line in pinned if line not in plan]
    assert not lost, f"{len(lost)} pinned runs are no longer planned as they were: {lost[:3]}"
