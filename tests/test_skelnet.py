"""SkelNet: the model family, stacked training, determinism, resume, predictions export."""
import dataclasses
import threading
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

import skelrepro.training.scheduler as tr
from skelrepro.data.manifest import data_id
from skelrepro.data.specs import get_spec
from skelrepro.eval.metrics import euler_errors, summarize
from skelrepro.analysis import headline
from skelrepro.experiments.context import context
from skelrepro.experiments.fill import fill
from skelrepro.experiments.records import ERROR_DTYPE
from skelrepro.models.skelnet import VARIANTS, ClippedSGD, StackedSkelNet
from skelrepro.models.skelnet_backprop import loss_and_grad
from skelrepro.reporting import export, names
from skelrepro.training.checkpoints import run_lock
from skelrepro.training.runs import RunConfig, snapshot_path
from skelrepro.training.scheduler import plan_groups, resume_iteration, train_runs
from skelrepro.training.loop import TrainRequest, train


def make(variant, dataset="h36m", k=1, seed=0):
    gens = [torch.Generator().manual_seed(seed + i) for i in range(k)]
    return StackedSkelNet(VARIANTS[variant], dataset, k, gens)


def sgd(config=VARIANTS["skelnet"]):
    return ClippedSGD(config.lr, config.clip, config.l2)


@pytest.mark.parametrize("variant,dataset,params", [
    ("skelnet", "h36m", 371_766), ("paper_widths", "h36m", 103_990),
    ("long_prior", "h36m", 1_595_702), ("skelnet", "cmu", 384_070),
])
def test_parameter_counts_match_protocol(variant, dataset, params):
    assert make(variant, dataset).n_parameters() == params


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_every_variant_rolls_out(variant):
    model = make(variant, k=2).eval()
    out = model.rollout(torch.randn(2, 3, 50, 54), 7)
    assert out.shape == (2, 3, 7, 54) and torch.isfinite(out).all()


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_hand_written_gradients_equal_autograd(variant):
    """float64, same dropout masks: loss and every gradient equal autograd's to rounding."""
    model = make(variant, k=2).double().train()
    obs = torch.randn(2, 4, 50, 54, dtype=torch.float64)
    target = torch.randn(2, 4, 7, 54, dtype=torch.float64)
    dropout = model.draw_dropout(7, 4)
    pred = model.rollout(obs, 7, dropout)
    loss = (pred - target).pow(2).mean(dim=(1, 2, 3)) + 0.001 * 0.5 * model.per_model_sq_norm()
    loss.sum().backward()
    reference = {name: p.grad.clone() for name, p in model.named_parameters()}
    model.zero_grad(set_to_none=True)
    fast, _ = loss_and_grad(model, obs, target, 0.001, dropout)
    assert torch.allclose(fast, loss.detach(), rtol=1e-13, atol=0)
    for name, p in model.named_parameters():
        scale = reference[name].abs().max()
        assert scale > 0, name
        assert torch.allclose(p.grad, reference[name], rtol=0, atol=1e-13 * float(scale)), name


def test_fast_step_equals_autograd_step():
    """The training step itself (clip + SGD) through both paths, float64."""
    a, b = make("skelnet", k=2).double(), make("skelnet", k=2).double()
    obs = torch.randn(2, 16, 50, 54, dtype=torch.float64)
    target = torch.randn(2, 16, 5, 54, dtype=torch.float64)
    dropout = a.draw_dropout(5, 16)
    a.autograd_step(obs, target, sgd(), dropout)
    loss_and_grad(b, obs, target, VARIANTS["skelnet"].l2, dropout)
    sgd().step(b)
    for (name, p), q in zip(a.named_parameters(), b.parameters()):
        assert torch.allclose(p, q, rtol=0, atol=1e-14), name


def test_dropout_rate_and_independence():
    model = make("skelnet", k=2)
    masks = model.draw_dropout(25, 16)
    kept = torch.cat([m.reshape(-1) for m in masks.values()])
    assert kept.unique().tolist() == [0.0, pytest.approx(1 / (1 - 13107 / 65536))]
    assert float((kept == 0).double().mean()) == pytest.approx(0.2, abs=0.002)
    alone = make("skelnet", k=1, seed=1).draw_dropout(25, 16)
    assert all(torch.equal(masks[n][:, 1], alone[n][:, 0]) for n in masks)  # model 1 = run alone


def test_residual_and_branch_structure():
    model = make("skelnet").eval()
    x = torch.randn(1, 4, 50, 54)
    with torch.no_grad():
        model.ws.zero_(); model.bs.zero_()
        assert torch.equal(model.rollout(x, 3)[0, :, 0], x[0, :, -1])  # zero update -> copy (+ x)
    model = make("skelnet")
    fast = dataclasses.replace(VARIANTS["skelnet"], lr=0.5)
    for _ in range(3):
        model.sgd_step(torch.randn(1, 16, 50, 54), torch.randn(1, 16, 5, 54), sgd(fast))
    assert torch.all(model.w1[0][model.mask1 == 0] == 0)  # branches never see other parts' dims


def test_per_model_gradient_clip():
    model = make("skelnet", k=2)
    before = [p.detach().clone() for p in model.parameters()]
    target = torch.randn(2, 16, 5, 54) * torch.tensor([100.0, 0.01])[:, None, None, None]
    model.sgd_step(torch.zeros(2, 16, 50, 54), target, sgd(dataclasses.replace(VARIANTS["skelnet"], lr=1.0, clip=5.0, l2=0.0)))
    step = [float(sum(((p.detach() - b).reshape(2, -1)[k] ** 2).sum()
                      for p, b in zip(model.parameters(), before)) ** 0.5) for k in range(2)]
    assert step[0] == pytest.approx(5.0, rel=1e-4)  # the big gradient is clipped to norm 5
    assert step[1] < 5.0


def test_stacking_is_invisible_and_resume_is_exact(synthetic_root, tmp_path):
    did = data_id(synthetic_root)
    runs = [RunConfig("h36m", "walking", 10, noise_std=0.1),
            RunConfig("h36m", "eating", 10, seed=1, noise_std=0.5)]

    def weights(cache, run):
        return torch.load(snapshot_path(run, did, 12, cache))["state"]

    train(runs, TrainRequest(synthetic_root, did, 12, cache=tmp_path / "a", checkpoint_every=4, progress=False))
    train(runs[1:], TrainRequest(synthetic_root, did, 12, cache=tmp_path / "b", checkpoint_every=4, progress=False))
    train(runs, TrainRequest(synthetic_root, did, 12, cache=tmp_path / "c", checkpoint_every=4,
                stop_after=10, progress=False))  # "killed" after 10: last checkpoint at 8
    assert not snapshot_path(runs[1], did, 12, tmp_path / "c").exists()
    train(runs, TrainRequest(synthetic_root, did, 12, cache=tmp_path / "c", checkpoint_every=4, progress=False))
    a, b, c = (weights(tmp_path / x, runs[1]) for x in "abc")
    for key in a:
        assert torch.equal(a[key], b[key]), key  # trained alone == trained stacked
        assert torch.equal(a[key], c[key]), key  # resumed == uninterrupted
    other = weights(tmp_path / "a", runs[0])
    assert not torch.equal(other["w2"], a["w2"])
    quieter = dataclasses.replace(runs[1], noise_std=0.1)
    train([quieter], TrainRequest(synthetic_root, did, 12, cache=tmp_path / "d", progress=False))
    assert not torch.equal(weights(tmp_path / "d", quieter)["w2"], a["w2"])  # the noise level acts
    logs = [pd.read_csv(tmp_path / x / "runs" / runs[0].key(did) / "log.csv") for x in "ac"]
    assert logs[0]["iteration"].iloc[0] == 1
    pd.testing.assert_frame_equal(logs[0], logs[1])  # the resumed run's training curve too


def test_stacked_runs_get_their_own_noise_level(synthetic_root, tmp_path):
    """Runs that differ only in noise_std stack together; each must train with its own
    level (a long-prior model, whose encoder frames are noisy inputs too)."""
    did = data_id(synthetic_root)
    runs = [RunConfig("h36m", "walking", 5, variant="long_prior", noise_std=v) for v in (0.0, 0.3, 0.5)]
    assert len(plan_groups(runs, 1)) == 1  # they do stack
    train(runs, TrainRequest(synthetic_root, did, 6, cache=tmp_path / "stacked", progress=False))
    for run in runs:
        train([run], TrainRequest(synthetic_root, did, 6, cache=tmp_path / "alone", progress=False))
        stacked, alone = (torch.load(snapshot_path(run, did, 6, tmp_path / c))["state"]
                          for c in ("stacked", "alone"))
        assert all(torch.equal(stacked[n], alone[n]) for n in alone), run.noise_std


def test_a_run_resumes_whatever_it_is_stacked_with(synthetic_root, tmp_path):
    did = data_id(synthetic_root)
    a, b, c = (RunConfig("h36m", x, 10) for x in ("walking", "eating", "smoking"))
    train([a, b], TrainRequest(synthetic_root, did, 8, cache=tmp_path / "x", checkpoint_every=4,
                stop_after=5, progress=False))  # both checkpointed at 4
    assert resume_iteration(b, did, tmp_path / "x") == 4
    train([c], TrainRequest(synthetic_root, did, 4, cache=tmp_path / "x", progress=False))  # c alone to 4
    train_runs([b, c], TrainRequest(synthetic_root, did, 8, cache=tmp_path / "x", progress=False))  # new stack
    train([b], TrainRequest(synthetic_root, did, 8, cache=tmp_path / "y", progress=False))
    for key, value in torch.load(snapshot_path(b, did, 8, tmp_path / "y"))["state"].items():
        assert torch.equal(torch.load(snapshot_path(b, did, 8, tmp_path / "x"))["state"][key], value)


@pytest.mark.slow
def test_sgd_step_learns_each_models_own_target():
    """Two stacked models, two constant-velocity worlds: each loss falls, each on its own."""
    torch.manual_seed(0)
    model = make("no_dropout", k=2)  # dropout noise would hide the trend in a short test
    seed = torch.randn(2, 16, 50, 54) * 0.3
    velocity = torch.tensor([0.05, -0.05])[:, None, None, None, None]
    target = seed[:, :, -1:, :] + velocity[:, 0] * torch.arange(1, 6)[None, None, :, None]
    first = model.sgd_step(seed, target, sgd())[1]
    for _ in range(300):
        last = model.sgd_step(seed, target, sgd())[1]
    assert torch.all(last < 0.7 * first), (first, last)


def test_plan_groups_balances_jobs():
    runs = [RunConfig("h36m", a, 25) for a in "abcdefghijk"] + [RunConfig("h36m", "x", 10)]
    groups = plan_groups(runs, 2)
    assert sorted(len(g) for g in groups) == [1, 5, 6]
    assert all(len({(r.t_out, r.variant) for r in g}) == 1 for g in groups)


def test_run_key_covers_the_configuration():
    base = RunConfig("h36m", "walking", 25)
    variants = [dataclasses.replace(base, seed=1), dataclasses.replace(base, t_out=10),
                dataclasses.replace(base, variant="no_branches"),
                dataclasses.replace(base, noise_std=0.1), dataclasses.replace(base, changes=(("lr", 0.02),))]
    keys = {base.key("d")} | {v.key("d") for v in variants}
    assert len(keys) == 6 and base.key("d") != base.key("other-data")


@pytest.fixture(scope="module")
def skelnet_records():
    """The smoke profile's SkelNet records (three seeds; the first at snapshots 10 to 60),
    made once in the session's smoke store, where notebook 02 (which nbval runs after the
    tests) reads them rather than training them again."""
    ctx = context("smoke", None, jobs=2)
    fill(ctx, None, ("skelnet",), log=lambda m: None)
    return ctx


# A table read from records carries their float16 errors: a mean of positive values each
# rounded to half an ulp is within that relative distance of the exact mean.
STORED = float(np.finfo(ERROR_DTYPE).eps) / 2


@pytest.mark.slow
def test_exported_predictions_rescore_to_the_table(skelnet_records, tmp_path):
    ctx = skelnet_records
    budget = ctx.profile.budget("skelnet")
    table, evals = headline.skelnet_table(ctx, "table1a", budget, ("srnn8",), ("MoF25",))
    assert {run.seed for run, _ in evals} == {0} and {run.dataset for run, _ in evals} == {"h36m", "cmu"}
    paths = export.export_predictions(evals, tmp_path / "out", "table1a")
    assert len(paths) == len(evals)
    for path in paths:
        z = np.load(path)
        assert z["prediction"].dtype == np.float32 and z["prediction"].shape[:2] == (8, 25)
        rows = table[(table.method == str(z["method"])) & (table.action == str(z["action"]))
                     & (table.dataset == str(z["dataset"]))]
        row = rows[rows.seed == "0"] if (rows.seed == "0").any() else rows[rows.seed == "seed 0"]  # one seed
        assert int(z["seed"]) == 0 and path.name.endswith("_seed0.npz")
        assert export.rescore(path)["MoF25"] == pytest.approx(row["value"].iloc[0], rel=STORED, abs=1e-6)


RESULTS = Path(__file__).resolve().parents[1] / "results"


def _committed_prediction_folders() -> list[tuple[str, str, str]]:
    """(folder, the table its files re-score to, metric) for every committed folder:
    table1{a,b}[_family], the baselines' rows in table1{a,b}_baselines."""
    out = []
    for folder in sorted(p.name for p in (RESULTS / "predictions").glob("table1*") if p.is_dir()):
        base, _, family = folder.partition("_")
        table = base if not family else f"{base}_{'baselines' if family in ('rrnn', 'css') else family}"
        out.append((folder, table, "MoF25" if base == "table1a" else "MoF10"))
    return out


def test_the_headline_predictions_are_committed():
    folders = {f for f, _, _ in _committed_prediction_folders()}
    assert {"table1a", "table1b"} <= folders, folders


@pytest.mark.parametrize("folder,table,metric", _committed_prediction_folders())
def test_committed_predictions_rescore_to_committed_tables(folder, table, metric):
    folder = RESULTS / "predictions" / folder
    df = pd.read_csv(RESULTS / "tables" / f"{table}.csv")
    ours = df[(df.protocol == "srnn8") & (df.metric == metric)]
    paths = sorted(folder.glob("*.npz"))
    assert paths
    for path in paths:
        z = np.load(path)
        row = ours[(ours.dataset == str(z["dataset"])) & (ours.action == str(z["action"]))
                   & (ours.method == str(z["method"]))]
        if "seed" in ours:  # a file re-scores to its seed's row (or the only row there is)
            own = row[row.seed.astype(str) == str(z["seed"])]
            row = own if len(own) else row[~row.seed.astype(str).str.fullmatch(r"\d+")]  # its only row
        assert len(row) == 1, path.name
        assert export.rescore(path)[metric] == pytest.approx(row["value"].iloc[0], abs=1e-5), path.name


def test_column_cut_diagnostic_on_committed_cmu_predictions():
    folder = RESULTS / "predictions" / "table1a"
    if not folder.is_dir():
        pytest.skip(f"{folder} not generated yet (python -m skelrepro.reproduce --profile cpu ...)")
    zv = pd.read_csv(RESULTS / "tables" / "zero_velocity.csv")
    zv = zv[(zv.dataset == "cmu") & (zv.protocol == "srnn8") & (zv.metric == "MoF25")]
    paths = sorted(folder.glob("cmu_*.npz"))
    cut = export.column_cut_table(paths)
    assert set(cut.method) == {names.METHOD, "zero-velocity"} and len(cut) == 2 * len(
        [p for p in paths if str(np.load(p)["method"]) == names.METHOD])
    assert (cut["first 96"] <= cut["every column"] + 1e-12).all()  # fewer dims, less error
    spec = get_spec("cmu")
    for path in paths:
        # the held-still frame rebuilt from the file scores what notebook 01 reports: the
        # same errors, once stored as the records store them (float16), and the table's six
        # decimals; at full precision, within float16's relative precision of that
        z = np.load(path)
        target, observed = z["ground_truth"].astype(np.float64), z["observed"].astype(np.float64)
        errors = euler_errors(np.repeat(observed[:, -1:], target.shape[1], axis=1), target,
                              spec.euler, observed=observed)
        printed = zv[zv.action == str(z["action"])]["value"].iloc[0]
        assert summarize(errors.astype(ERROR_DTYPE).astype(np.float64))["MoF25"] == pytest.approx(
            printed, abs=1e-6)
        row = cut[(cut.method == "zero-velocity") & (cut.action == str(z["action"]))]
        if len(row):
            assert row["every column"].iloc[0] == pytest.approx(printed, rel=2.0 ** -11)
    path = paths[0]
    assert export.rescore(path, columns=117) == export.rescore(path)


@pytest.mark.slow
def test_test_set_selection_is_the_minimum_and_labelled(skelnet_records):
    ctx = skelnet_records
    snaps = (10, 20, 40, 60)
    eating = next(r for r in ctx.runs("table1b") if r.seed == 0 and r.action == "eating")
    values = [ctx.results.evaluation(eating, it, "srnn8", "eating").summary()["MoF10"] for it in snaps]
    sel = headline.test_selection_table(ctx, "table1b", ctx.runs("table1b"), snaps, "MoF10")
    row = sel[(sel.dataset == "h36m") & (sel.action == "eating")].iloc[0]
    assert row["value"] == pytest.approx(min(values), abs=1e-12) and row["method"] == headline.SELECTED
    assert f"iteration {snaps[int(np.argmin(values))]}" in row["note"] and "TEST set" in row["note"]


def test_two_trainers_sharing_a_cache_never_train_one_run_twice(synthetic_root, tmp_path):
    did, cache = data_id(synthetic_root), tmp_path / "cache"
    held, free = RunConfig("h36m", "walking", 10), RunConfig("h36m", "eating", 10)
    with run_lock(held, did, cache) as got:  # "another process" is training ``held``
        assert got
        other = threading.Thread(target=train_runs, args=(
            [held, free], TrainRequest(synthetic_root, did, 3, cache=cache, progress=False)))
        other.start()
        for _ in range(600):  # it trains what it can, then waits
            if snapshot_path(free, did, 3, cache).exists():
                break
            other.join(0.1)
        assert snapshot_path(free, did, 3, cache).exists()
        assert other.is_alive() and not snapshot_path(held, did, 3, cache).exists()
    other.join(60)  # the lock is released: it goes on and trains the run it waited for
    assert not other.is_alive() and snapshot_path(held, did, 3, cache).exists()


def test_a_trainer_locks_a_run_only_when_it_starts_it(synthetic_root, tmp_path, monkeypatch):
    """So a second trainer given the same list can take the runs the first has not reached."""
    did, cache = data_id(synthetic_root), tmp_path / "cache"
    first, later = RunConfig("h36m", "walking", 25), RunConfig("h36m", "walking", 10)  # two groups
    started, release, seen = threading.Event(), threading.Event(), {}
    real = tr.train

    def slow(runs, *a, **k):
        if runs[0] == first:
            started.set()
            release.wait(60)
        real(runs, *a, **k)
    monkeypatch.setattr(tr, "train", slow)
    worker = threading.Thread(target=tr.train_runs, args=(
        [first, later], TrainRequest(synthetic_root, did, 2, cache=cache, progress=False)))
    worker.start()
    assert started.wait(60)
    for name, run in (("first", first), ("later", later)):
        with run_lock(run, did, cache) as got:  # free only if no trainer holds it
            seen[name] = got
    release.set()
    worker.join(60)
    assert seen == {"first": False, "later": True}
    assert all(snapshot_path(r, did, 2, cache).exists() for r in (first, later))


@pytest.mark.slow
def test_a_table_of_several_seeds_keeps_each_seed_and_shows_their_mean_and_spread(skelnet_records, tmp_path):
    from skelrepro.reporting.tables import main_rows, to_markdown
    ctx = skelnet_records
    seeds = [str(s) for s in ctx.profile.seeds]
    assert len(seeds) == 3
    table, first = headline.skelnet_table(ctx, "table1a", ctx.profile.budget("skelnet"), ("srnn8",), ("MoF25",))
    ours = table[(table.method == names.METHOD) & (table.dataset == "h36m")]
    assert sorted(set(ours.seed)) == [*seeds, "mean"]
    assert {k[0].seed for k in first} == {0}  # the first seed's evaluations, for export
    for action in [*ctx.avail["h36m"][:2], "average"]:
        by = ours[ours.action == action].set_index("seed")["value"]
        values = [by[s] for s in seeds]
        assert by["mean"] == pytest.approx(np.mean(values), abs=1e-12)
        sd = ours[(ours.action == action) & (ours.seed == "mean")]["seed_sd"].iloc[0]
        assert sd == pytest.approx(np.std(values, ddof=1), abs=1e-12) and sd > 0
    assert set(table[table.method == names.ZERO_VELOCITY].seed) == {"no training"}
    one_seed = table[table.method == names.PER_ACTION]  # the CMU per-action models: seed 0 alone
    assert len(one_seed) and set(one_seed.seed) == {"seed 0"} and one_seed.seed_sd.isna().all()
    assert len(main_rows(table)) == len(table[table.seed.isin(["mean", "seed 0", "no training"])])
    md = to_markdown(table, "t")
    assert " ± " in md and "the CSV keeps each seed's row" in md
    paths = export.export_predictions(first, tmp_path / "out", "table1a")
    assert all(p.name.endswith("_seed0.npz") for p in paths)
    export.export_predictions(first, tmp_path / "out", "table1a")  # again: no stale file stays
    assert sorted((tmp_path / "out" / "predictions" / "table1a").glob("*.npz")) == sorted(paths)


def test_closeness_averages_the_mean_rows_and_spreads_the_seeds():
    rows = []
    for seed, deltas in (("0", (0.10, -0.30)), ("1", (0.20, -0.10)), ("mean", (0.15, -0.20))):
        for action, d in zip(("walking", "eating"), deltas):
            rows.append(dict(dataset="h36m", protocol="srnn8", method=names.METHOD, action=action,
                             delta=d, seed=seed))
    rows.append(dict(dataset="h36m", protocol="srnn8", method=names.METHOD, action="average",
                     delta=9.0, seed="mean"))  # an average row is not an action
    rows.append(dict(dataset="h36m", protocol="win256", method=names.METHOD, action="walking",
                     delta=9.0, seed="mean"))  # nor is another protocol
    got = headline.closeness({"table1a": pd.DataFrame(rows)}).iloc[0]
    assert got["actions"] == 2 and got["mean |ours - paper|"] == pytest.approx(0.175)
    assert got["seeds"] == 2 and (got["seed min"], got["seed max"]) == (0.15, 0.2)
    assert got["seed sd"] == pytest.approx(0.05 / np.sqrt(2), abs=1e-3)
