"""The results store: records written atomically and refused by name when damaged, run keys
that do not move, per-family code versions, and ``train --hours`` filling the store in
bounded steps (on the synthetic data)."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skelrepro.__main__ import main
from skelrepro.data.specs import get_spec
from skelrepro.eval.metrics import euler_errors
from skelrepro.eval.protocol import SOURCE_LEN, window_frames, windows_for
from skelrepro.experiments.evaldata import run_eval_data
from skelrepro.experiments import fill as fill_module
from skelrepro.experiments.context import context
from skelrepro.experiments.fill import fill
from skelrepro.experiments.plan import CURVE_RUNS, LONG, SHORT, headline_run, skeltnet_runs
from skelrepro.experiments.profiles import get_profile
from skelrepro.experiments.evaldata import evaluate_runs
from skelrepro.experiments.records import contents_for, plan_contents, store_for
from skelrepro.experiments.results import Results
from skelrepro.models.registry import FAMILIES
from skelrepro.store.record import Record, Store, StoreError, read_record, write_record
from skelrepro.training.runs import POOLED

DATA_ID = "manifest-3345be40c2967b32"  # our copy of the real data; a key is a pure function of it
# Keys the committed store and every run cache hold: a change that moves one orphans its
# record and its weights, so it must be deliberate (and bump that family's code_version).
PINNED = {
    "skelnet h36m/walking T=25 seed 0": (lambda: headline_run("h36m", "walking", LONG, 0), "d5af31cbe89eab24"),
    "skelnet cmu/all T=10 seed 1 noise 0.3": (lambda: headline_run("cmu", POOLED, SHORT, 1, noise_std=0.3),
                                              "2c3f00b5e279675f"),
    "crnn curve": (lambda: CURVE_RUNS["crnn"], "3472837fc7874200"),
    "rrnn curve": (lambda: CURVE_RUNS["rrnn"], "54f2bc2311998621"),
    "css curve": (lambda: CURVE_RUNS["css"], "ae901a98a7a20edb"),  # CSS at code version 3
    "Skel-TNet h36m/walking": (lambda: _merging(), "7b115f0100393909"),
}


def _merging():
    return skeltnet_runs({"h36m": ["walking"]}, get_profile("cpu"))[("Skel-TNet", "h36m", "walking", SHORT)]


@pytest.mark.parametrize("name", PINNED)
def test_run_keys_do_not_move(name):
    make, key = PINNED[name]
    assert make().key(DATA_ID) == key


def test_a_family_code_version_moves_its_own_keys_and_those_of_runs_reading_it(monkeypatch):
    before = {name: make().key(DATA_ID) for name, (make, _) in PINNED.items()}
    monkeypatch.setitem(FAMILIES, "crnn", dataclasses.replace(FAMILIES["crnn"], code_version=3))
    after = {name: make().key(DATA_ID) for name, (make, _) in PINNED.items()}
    moved = {name for name in before if before[name] != after[name]}
    assert moved == {"crnn curve", "Skel-TNet h36m/walking"}  # the merge reads a C-RNN


# ------------------------------------------------------------------ the record file
def _record() -> Record:
    r = Record({"key": "k1", "profile": "cpu"})
    r.add(np.arange(12, dtype=np.float16).reshape(3, 4), kind="errors", iteration=10, protocol="srnn8",
          action="walking", t_out=4, predictor="model", part="complete", noise=0.0)
    r.add(np.array([1.0, 2.0]), kind="log", column="loss")
    return r


def test_a_record_reads_back_with_numpy_alone(tmp_path):
    path = write_record(tmp_path / "cpu" / "k1.npz", _record())
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        (entry,) = [e for e in meta["index"] if e["kind"] == "errors"]
        assert z[entry["array"]].shape == (3, 4)
    back = read_record(path, "k1")
    assert np.array_equal(back.errors(10, "srnn8", "walking"), np.arange(12).reshape(3, 4))
    assert list(back.log()["loss"]) == [1.0, 2.0]
    assert not list(tmp_path.rglob("*.tmp"))  # nothing left beside it


def test_a_cut_file_is_refused_by_name(tmp_path):
    path = write_record(tmp_path / "cpu" / "k1.npz", _record())
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(StoreError, match=r"k1\.npz: damaged record .*delete it and run"):
        read_record(path)


def test_an_altered_array_is_refused_by_its_checksum(tmp_path):
    path = write_record(tmp_path / "cpu" / "k1.npz", _record())
    with np.load(path) as z:
        payload = {n: z[n] for n in z.files}
    payload["a0"] = payload["a0"] + np.float16(1)  # a whole, readable file with other numbers
    np.savez_compressed(path, **payload)
    with pytest.raises(StoreError, match="do not match the checksum"):
        read_record(path)


def test_a_record_of_another_run_or_format_is_refused(tmp_path):
    path = write_record(tmp_path / "cpu" / "k1.npz", _record())
    with pytest.raises(StoreError, match="holds run 'k1', not 'k2'"):
        read_record(path, "k2")
    np.savez_compressed(path, meta=np.array(json.dumps({"format": 99})))
    with pytest.raises(StoreError, match="not a format-1 record"):
        read_record(path)
    with pytest.raises(StoreError, match="no such record"):
        read_record(tmp_path / "cpu" / "absent.npz")


def test_a_failed_write_leaves_no_file(tmp_path, monkeypatch):
    def boom(*a, **k):
        raise OSError("disk full")
    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(OSError):
        write_record(tmp_path / "cpu" / "k1.npz", _record())
    assert not list((tmp_path / "cpu").iterdir())


# ------------------------------------------------------------------ train --hours
SMALL = ("crnn_curve", "rrnn_curve", "skeltnet")  # one curve each and a merging chain


@pytest.fixture
def ctx(synthetic_root, tmp_path, monkeypatch):
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache"))
    return context("smoke", str(synthetic_root), out_dir=str(tmp_path / "out"), jobs=1)


def test_a_batch_of_plain_runs_is_one_per_worker_and_a_stack_is_whole(ctx):
    """SkelNet's runs of one shape stack into one batch; a C-RNN batch holds one run per
    worker, so each C-RNN record is written when its run is done."""
    contents = contents_for(ctx, ("skeltnet",))
    queue = fill_module.units(ctx, contents, {})
    tier = lambda u: fill_module.tier(u.record[-1])  # noqa: E731
    families = lambda bs: [{c.run.family for c in b.record} for b in bs]  # noqa: E731
    crnn = [u for u in queue if u.record[0].run.family == "crnn"]
    assert len(crnn) > 2
    for width in (1, 2):
        out = fill_module.batches(queue, tier, width)
        assert sum(len(b.record) for b in out) == len(queue)
        plain = [b for b, f in zip(out, families(out)) if f == {"crnn"}]
        assert max(len(b.record) for b in plain) == width and len(plain) >= -(-len(crnn) // width)
        assert width > 1 or len(plain) == len(crnn)
    stacks = [b for b, f in zip(out, families(out)) if f == {"skelnet"}]
    assert any(len(b.record) > 2 for b in stacks)


def test_a_skelnet_batch_is_taken_one_stack_at_a_time(ctx, monkeypatch):
    """A batch that trains as several stacks is cut after the first, so that each stack's
    records are written when it is done."""
    from skelrepro.training import scheduler
    monkeypatch.setattr(scheduler, "MAX_STACK_PARAMETERS", 1_000_000)  # a few SkelNets a stack
    contents = contents_for(ctx, ("skelnet",))
    queue = fill_module.batches(fill_module.units(ctx, contents, {}), lambda u: fill_module.tier(u.record[-1]))
    batch = max(queue, key=lambda u: len(u.record))
    runs = [r for r, _, _ in batch.train]
    assert len(scheduler.plan_groups(runs, 1)) > 2
    stacks = [set(g) for g in scheduler.plan_groups(runs, 1)]
    head, rest = fill_module.first_stacks(batch, ctx.data_id, 1)
    assert {r for r, _, _ in head.train} == stacks[0]
    assert [c.run for c in head.record] == [r for r, _, _ in head.train]
    assert sorted(c.run.key(ctx.data_id) for c in head.record + rest.record) == sorted(r.key(ctx.data_id) for r in runs)
    two, _ = fill_module.first_stacks(batch, ctx.data_id, 2)  # two workers: two stacks at once
    assert {r for r, _, _ in two.train} == stacks[0] | stacks[1]


@pytest.fixture(scope="module")
def filled(synthetic_root, tmp_path_factory):
    """SMALL's records, filled once for the module's slow tests (its own cache and store)."""
    base = tmp_path_factory.mktemp("filled")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SKELREPRO_CACHE", str(base / "cache"))
        ctx = context("smoke", str(synthetic_root), out_dir=str(base / "out"), jobs=1)
        report = fill(ctx, 1.0, SMALL, log=lambda m: None)
    return ctx, report, base / "cache"


@pytest.mark.slow
def test_train_hours_fills_the_store_and_a_second_step_trains_nothing(filled, monkeypatch, tmp_path):
    ctx, report, _ = filled
    contents = contents_for(ctx, SMALL)
    store = store_for(ctx)
    assert len(report.recorded) == len(contents) == len(store.keys()) and not report.skipped
    for c in contents.values():
        rec = store.read(c.run.key(ctx.data_id))
        assert rec.meta["code_version"] == FAMILIES[c.run.family].code_version
        assert sorted({e["iteration"] for e in rec.find(kind="errors")}) == list(c.iterations)
        assert len(rec.log()) > 0
    merged = [c for c in contents.values() if len(c.run.upstream) == 2]
    assert merged and all(store.read(c.run.key(ctx.data_id)).find(predictor="upstream mean") for c in merged)

    def refuse(*a, **k):
        raise AssertionError("a full store trains nothing")
    with monkeypatch.context() as mp:
        mp.setattr(fill_module, "train_runs", refuse)
        mp.setattr(fill_module, "make_record", refuse)
        assert fill(ctx, 1.0, SMALL, log=lambda m: None).recorded == []

    # the same records again, from an empty run cache: training is deterministic
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache2"))
    again = context("smoke", str(ctx.root), out_dir=str(tmp_path / "out2"), jobs=1)
    fill(again, 1.0, ("crnn_curve", "rrnn_curve"), log=lambda m: None)
    assert len(store_for(again).keys()) == 2
    for key in store_for(again).keys():
        assert store_for(again).read(key).meta["sha256"] == store.read(key).meta["sha256"]


@pytest.mark.slow
def test_a_stored_prediction_rescores_to_its_record_errors(filled, synthetic_root):
    ctx, _, _ = filled
    store = store_for(ctx)
    checked = 0
    for c in contents_for(ctx, SMALL).values():
        if c.exported is None:
            continue
        rec = store.read(c.run.key(ctx.data_id))
        spec = get_spec(c.run.dataset)
        for entry in rec.find(kind="prediction"):
            data = run_eval_data(c.run, synthetic_root, entry["action"])
            windows = windows_for(data, entry["action"], "srnn8", entry["t_out"])
            assert np.array_equal(windows.starts, rec.get(kind="starts", action=entry["action"],
                                                         t_out=entry["t_out"]))
            raw = data.unnormalize(data.normalize(window_frames(data, windows)))
            errs = euler_errors(rec.arrays[entry["array"]].astype(np.float64), raw[:, SOURCE_LEN:],
                                spec.euler, observed=raw[:, :SOURCE_LEN])
            stored = rec.errors(entry["iteration"], "srnn8", entry["action"], entry["t_out"])
            np.testing.assert_allclose(errs, stored, rtol=2 ** -10, atol=1e-4)  # float16 storage
            checked += 1
    assert checked


def test_hours_stop_before_a_unit_that_does_not_fit(ctx):
    report = fill(ctx, 0.01, ("crnn_curve",), log=lambda m: None)  # 36 s: under the evaluation margin
    assert report.recorded == [] and report.skipped and not report.stopped.startswith("the") and not store_for(ctx).keys()


@pytest.mark.slow
def test_the_plan_counts_records_held_and_missing(ctx, capsys, synthetic_root, tmp_path):
    fill(ctx, 1.0, ("crnn_curve",), log=lambda m: None)
    assert main(["train", "--profile", "smoke", "--data", str(synthetic_root), "--out", str(tmp_path / "out"),
                 "--plan", "--format", "json", "--tables", "crnn_curve", "rrnn_curve"]) == 0
    rows = {r["table"]: r for r in json.loads(capsys.readouterr().out)["tables"]}
    assert (rows["crnn_curve"]["records held"], rows["crnn_curve"]["to train"]) == (1, 0)
    assert (rows["rrnn_curve"]["records missing"], rows["rrnn_curve"]["to train"]) == (1, 3)


def test_a_damaged_record_in_the_store_is_named(ctx):
    fill(ctx, 1.0, ("crnn_curve",), log=lambda m: None)
    store = store_for(ctx)
    (key,) = store.keys()
    store.path(key).write_bytes(b"not a record")
    with pytest.raises(StoreError, match=f"{key}.npz: damaged record"):
        store.read(key)


def test_store_paths_are_per_profile(tmp_path):
    assert Store(tmp_path, "cpu").path("abc") == tmp_path / "cpu" / "abc.npz"


@pytest.mark.slow
def test_stored_evaluations_are_the_weights_evaluations_at_float16(filled, monkeypatch):
    ctx, _, cache = filled
    monkeypatch.setenv("SKELREPRO_CACHE", str(cache))
    results = Results(ctx)
    compared = 0
    for c in contents_for(ctx, SMALL).values():
        for it, protocols in c.readings:
            for protocol in protocols:
                if c.run.family == "css" or c.run.upstream:  # first frames / chains: the same path
                    continue
                live = evaluate_runs([c.run], ctx.root, ctx.avail, it, protocol)
                stored = results.evaluations([c.run], it, protocol)
                assert live.keys() == stored.keys()
                for k, ev in live.items():
                    np.testing.assert_allclose(stored[k].errors, ev.errors, rtol=2 ** -11, atol=1e-7)
                    assert np.array_equal(stored[k].windows.starts, ev.windows.starts)
                    compared += 1
    assert compared


def test_a_missing_record_names_itself_and_the_command(ctx):
    run = contents_for(ctx, ("crnn_curve",))
    (run,) = run
    with pytest.raises(StoreError, match=r"no record of crnn .*train --profile smoke"):
        Results(ctx).evaluation(run, 10, "srnn8", "walking")


REPO_STORE = Path(__file__).resolve().parents[1] / "results" / "store"
MAX_AVERAGE_KB, MAX_PROFILE_MB = 48, 25  # the store's size limits (docs/store.md)


def test_every_committed_record_is_whole_and_where_its_key_says():
    paths = sorted(REPO_STORE.glob("*/*.npz"))
    if not paths:
        pytest.skip("no record committed yet")
    for path in paths:
        rec = read_record(path, path.stem)
        assert rec.meta["profile"] == path.parent.name, path
        assert rec.meta["code_version"] == FAMILIES[rec.meta["family"]].code_version, path
    for profile in {p.parent.name for p in paths}:
        sizes = [p.stat().st_size for p in paths if p.parent.name == profile]
        references = [p.stat().st_size for p in (REPO_STORE / profile / "reference").glob("*/*.npz")]
        assert sum(sizes) + sum(references) <= MAX_PROFILE_MB * 1024 ** 2, profile
        plan = pd.read_csv(REPO_STORE.parents[0] / "plans" / f"{profile}.csv")
        planned = int(plan.loc[plan["table"] == "total (distinct runs)", "runs"].iloc[0])
        if len(sizes) == planned:  # the average is the whole profile's (a partial fill's says little)
            assert sum(sizes) / len(sizes) <= MAX_AVERAGE_KB * 1024, profile


def test_store_check_reports_a_damaged_record(tmp_path, capsys):
    write_record(tmp_path / "cpu" / "k1.npz", _record())
    (tmp_path / "cpu" / "k2.npz").write_bytes(b"cut")
    reference = tmp_path / "cpu" / "reference" / "manifest-0" / "h36m-walking.npz"
    reference.parent.mkdir(parents=True)
    reference.write_bytes(b"cut")
    assert main(["store", "check", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "k2.npz: damaged record" in out and "1 of 3 files whole" in out
    assert f"{reference}: damaged record" in out and "run the notebook with --data" in out
    assert "cpu: 2 records" in out and "1 reference files" in out


@pytest.mark.slow
def test_the_deadline_stops_a_run_in_progress_and_every_record_written_is_whole(ctx, monkeypatch):
    monkeypatch.setattr(fill_module, "SLOWDOWN", 0.0)  # every unit looks as if it fits
    monkeypatch.setattr(fill_module, "EVAL_MARGIN_S", 0.0)
    report = fill(ctx, 3 / 3600, ("skeltnet",), log=lambda m: None)  # 3 s of a minute's work
    assert report.stopped.startswith("the 0.000833333 h were up")
    store = store_for(ctx)
    assert len(store.keys()) == len(report.recorded) < len(contents_for(ctx, ("skeltnet",)))
    for key in store.keys():
        store.read(key)
    assert not list(store.folder.glob("*.tmp")) if store.folder.is_dir() else True


@pytest.mark.slow
def test_notebook_04_reads_records_and_never_weights(filled, monkeypatch):
    """With every record present, notebook 04's library path trains nothing and loads no
    snapshot: the trainer and both snapshot loaders raise."""
    from skelrepro.analysis import skeltnet
    from skelrepro.training import checkpoints, scheduler, snapshots

    ctx, _, _ = filled
    def refuse(*a, **k):
        raise AssertionError("weights were read or trained")
    for module, name in ((fill_module, "train_runs"), (scheduler, "train_runs"), (snapshots, "load_snapshot"),
                         (checkpoints, "load_snapshot_state"), (fill_module, "make_record")):
        monkeypatch.setattr(module, name, refuse)
    fresh = context("smoke", str(ctx.root), out_dir=str(ctx.out_dir), jobs=1)
    fresh.train("crnn_curve", "skeltnet")
    evals = {p: skeltnet.evaluations(fresh, p) for p in fresh.profile.protocols}
    assert len(skeltnet.table5(fresh, evals)) and len(skeltnet.merge_weights(fresh))
    assert len(skeltnet.table1(fresh, evals, 10)) and len(skeltnet.table6(fresh, evals))
    assert len(skeltnet.crnn_curve(fresh)) and len(skeltnet.loss_terms(fresh))
    assert skeltnet.ledger_rows(fresh, evals)


@pytest.mark.slow
def test_a_record_made_for_a_study_stops_at_its_budget_and_grows_when_more_is_read(ctx):
    """The study (Table 4, 20 iterations in smoke) reads the headline runs' first seed too:
    its fill trains them to 20, not to the headline's 60; the headline fill goes on to 60."""
    fill(ctx, 1.0, ("table4",), log=lambda m: None)
    store = store_for(ctx)
    shared = [c for c in contents_for(ctx, ("skelnet",)).values() if store.has(c.run.key(ctx.data_id))]
    assert shared  # the clean study runs are headline runs
    for c in shared:
        assert store.read(c.run.key(ctx.data_id)).meta["trained_to"] == ctx.profile.study_iterations
    results = Results(ctx)  # read once before the record grows: it must see the new file
    first = shared[0]
    results.evaluation(first.run, ctx.profile.study_iterations, "srnn8", first.actions[0])
    fill(ctx, 1.0, ("skelnet",), log=lambda m: None)
    assert results.evaluation(first.run, ctx.profile.iterations, "srnn8", first.actions[0]).errors.size
    for c in shared:
        rec = store.read(c.run.key(ctx.data_id))
        assert rec.meta["trained_to"] == ctx.profile.iterations and rec.meta["iterations"] == list(c.iterations)


def test_committed_headline_records_give_the_committed_table_1b_seed_rows():
    """Records made on another machine, from an empty run cache, against Table 1(b) as it
    was computed from weights: every stored value is within float16's 2^-11 of the float64
    one, so each mean is within 2^-11 of its value (and the table's 6 decimals)."""
    table = pd.read_csv(REPO_STORE.parents[0] / "tables" / "table1b.csv")
    table = table[(table.metric == "MoF10") & (table.seed.astype(str) == "0")
                  & table.method.str.startswith("SkelNet")]
    compared = 0
    for path in sorted((REPO_STORE / "cpu").glob("*.npz")):
        rec = read_record(path, path.stem)
        run = rec.meta["run"]
        if not (run.get("family", "skelnet") == "skelnet" and run["variant"] == "skelnet"
                and run["t_out"] == SHORT and run["seed"] == 0 and not run["noise_std"]):
            continue
        for e in rec.find(kind="errors", part="complete", iteration=15_000):
            row = table[(table.dataset == run["dataset"]) & (table.protocol == e["protocol"])
                        & (table.action == e["action"])]
            if len(row):
                value = float(row["value"].iloc[0])
                mean = rec.arrays[e["array"]].astype(np.float64).mean()
                assert abs(mean - value) <= value * 2 ** -11 + 1e-6, (path.name, e["action"], e["protocol"])
                compared += 1
    if not compared:
        pytest.skip("no committed record of Table 1(b)'s first seed yet")


@pytest.mark.slow
@pytest.mark.realdata
def test_every_committed_prediction_rescores_from_the_raw_data_to_its_record_errors(real_root):
    """Independent re-scoring of the committed store: each kept srnn8 prediction, against
    the raw files' windows (found again from the data, not from the record), gives the
    errors its record holds, to float16's storage."""
    ctx = context("cpu", str(real_root))
    runs = {r.key(ctx.data_id): r for r in plan_contents(ctx)}
    checked = 0
    for path in sorted((REPO_STORE / "cpu").glob("*.npz")):
        rec = read_record(path, path.stem)
        for entry in rec.find(kind="prediction"):
            run = runs[path.stem]
            data = run_eval_data(run, real_root, entry["action"])
            windows = windows_for(data, entry["action"], "srnn8", entry["t_out"])
            raw = data.unnormalize(data.normalize(window_frames(data, windows)))
            errs = euler_errors(rec.arrays[entry["array"]].astype(np.float64), raw[:, SOURCE_LEN:],
                                get_spec(run.dataset).euler, observed=raw[:, :SOURCE_LEN])
            stored = rec.errors(entry["iteration"], "srnn8", entry["action"], entry["t_out"])
            np.testing.assert_allclose(errs, stored, rtol=2 ** -10, atol=1e-4, err_msg=f"{path.name} {entry['action']}")
            checked += 1
    if not checked:
        pytest.skip("no committed record keeps a prediction yet")
