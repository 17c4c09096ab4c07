"""Every exercise's solution (notebooks/solutions/) runs and gives what its exercise says it
should. Each check compares the solution with the same value found another way: the
library's own evaluation, a count from the model, a published number or a hand computation
on the committed tables. ``test_a_broken_solution_fails_its_check`` breaks each solution
on purpose and sees its check fail, so no check holds by construction."""
from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skelrepro.eval.evaluation import evaluate
from skelrepro.experiments.context import context
from skelrepro.experiments.evaldata import eval_data
from skelrepro.experiments.plan import NOISE_LEVELS
from skelrepro.models.crnn import VARIANTS as CRNN
from skelrepro.models.zero_velocity import zero_velocity
from skelrepro.reporting.export import rescore

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"


def solutions(name: str):
    path = REPO / "notebooks" / "solutions" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def ctx(synthetic_root):
    return context("smoke", str(synthetic_root))


def test_every_notebook_has_its_solutions_and_at_least_two_exercises():
    for nb in sorted((REPO / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        module = solutions(f"ex{nb.stem}")
        text = "".join("".join(c["source"]) for c in json.loads(nb.read_text())["cells"])
        named = [n for n in dir(module) if f"solutions/ex{nb.stem}.py" in text and f"`{n}`" in text]
        assert text.count("**Exercise") >= 2, nb.name
        assert len(named) >= 2, (nb.name, named)


# ---------------------------------------------------------------- the checks, one per notebook
def check_01(m, ctx):
    spread = m.eight_window_spread(ctx, "h36m", "walking")
    data = eval_data("h36m", ctx.root, "walking")
    srnn8 = evaluate(data, "walking", "srnn8", 25, zero_velocity).summary()["MoF25"]
    win256 = evaluate(data, "walking", "win256", 25, zero_velocity)
    assert len(spread) == len(win256.windows) // 8
    assert spread["MoF25"].iloc[0] == pytest.approx(srnn8)  # set 0 is srnn8 itself
    # the sets partition the windows: their mean is the 256-window number
    assert spread["MoF25"].mean() == pytest.approx(win256.summary()["MoF25"])
    order = np.argsort(np.argsort(spread["MoF25"].to_numpy(), kind="stable"), kind="stable") + 1
    assert (spread["rank"].to_numpy() <= order).all() and spread["rank"].min() == 1
    moved = m.kept_dims_matter(ctx, "h36m", "walking")
    assert moved["error"] == pytest.approx(evaluate(data, "walking", "srnn8", 25, zero_velocity).errors[0, 9])
    assert moved["scored joint turned"] > moved["error"]
    assert np.isnan(moved["unscored joint turned"]) or moved["unscored joint turned"] == moved["error"]


def check_02(m, ctx):
    far = m.residual_at_init()
    assert far["skelnet"] < 0.5 * far["no_residual"]  # "+ x": the untrained net starts at the pose
    formula, counted = m.paper_width_parameters()
    assert formula == counted == 103_990  # the model's count (tests/test_skelnet.py)


def check_03(m, ctx):
    t = m.two_readings(ctx, "h36m", "walking")
    assert list(t[t.reading == "std"]["std"]) == list(NOISE_LEVELS)
    assert np.allclose(t[t.reading == "variance"]["std"], np.sqrt(NOISE_LEVELS))  # sigma = sqrt(value)
    data = eval_data("h36m", ctx.root, "walking")
    row = t[(t.reading == "variance") & (t.level == NOISE_LEVELS[-1])].iloc[0]
    assert row["MoF25"] == pytest.approx(evaluate(data, "walking", "srnn8", 25, zero_velocity,
                                                  np.sqrt(NOISE_LEVELS[-1])).summary()["MoF25"])
    wide = t.pivot(index="level", columns="reading", values="MoF25")
    assert (wide["variance"] > wide["std"]).all()  # sqrt(v) > v below 1: more noise
    draws = m.noise_draws(ctx, "h36m", "walking", 0.3)
    assert draws["identical"] is True
    assert draws["official"] == pytest.approx(evaluate(data, "walking", "srnn8", 25, zero_velocity, 0.3).summary()["MoF25"])
    fresh = np.asarray(draws["fresh"])
    assert len(fresh) == 5 and len(set(fresh)) == 5 and draws["official"] not in fresh
    clean = evaluate(data, "walking", "srnn8", 25, zero_velocity).summary()["MoF25"]
    assert (fresh > clean).all()  # noise on the input, whichever draw, costs zero-velocity accuracy


def check_04(m, ctx):
    c, d, b = CRNN["crnn"], 54, 16
    for hidden in (1024, 512):
        got = m.frame_products(hidden)
        gru = (d + hidden) * 3 * hidden  # by hand: the gates (2H) and the candidate (H) on [x; h]
        decoder = hidden * c.projection + c.projection * c.fc + c.fc * d
        assert got["multiply-adds"] == b * (gru + decoder), hidden
        assert got["GRU share"] == pytest.approx(gru / (gru + decoder))
    assert m.frame_products(512)["GRU share"] < m.frame_products(1024)["GRU share"]
    assert m.merge_by_averaging() < 1e-6


def check_05(m, ctx):
    widths = m.interval_width(ctx, "h36m")
    by = widths.set_index("protocol")
    assert by.loc["win256", "width"] < by.loc["srnn8", "width"]
    # the gap is the difference of the two predictors' averages over the actions
    data = {a: eval_data("h36m", ctx.root, a) for a in ctx.avail["h36m"]}
    zv = np.mean([evaluate(d, a, "win256", 25, zero_velocity).summary()["MoF25"] for a, d in data.items()])
    cv = np.mean([evaluate(d, a, "win256", 25, m.constant_velocity).summary()["MoF25"] for a, d in data.items()])
    assert by.loc["win256", "difference"] == pytest.approx(cv - zv)
    table3 = pd.read_csv(RESULTS / "tables" / "table3.csv")
    ahead = m.rows_ahead_of_zero_velocity(table3)
    avg = table3[(table3.action == "average") & (table3.protocol == "srnn8")]
    row = ahead.iloc[0]
    zero = avg[(avg.dataset == row.dataset) & avg.method.str.startswith("zero-velocity")]["value"].item()
    mine = avg[(avg.dataset == row.dataset) & (avg.method == row.method)]["value"].item()
    assert row["ahead"] == pytest.approx(zero - mine)
    assert set(ahead["dataset"]) == {"h36m", "cmu"} and len(ahead) == len(avg) - 2


@pytest.fixture(scope="module")
def committed_cells(tmp_path_factory):
    """The committed tables that carry both paper columns (the others, from older
    commits, wait for the regeneration), as notebook 06 reads them."""
    out = tmp_path_factory.mktemp("committed")
    (out / "tables").mkdir()
    for f in sorted((RESULTS / "tables").glob("*.csv")):
        if "paper_published" in pd.read_csv(f, nrows=0).columns:
            shutil.copy(f, out / "tables" / f.name)
    return solutions("ex06_summary").cells_of(out)


def check_06(m, cells):
    from skelrepro.analysis import summary
    ours = m.mean_abs_delta(cells)
    assert len(ours.dropna())
    v = summary.verdicts(cells)
    for (table, dataset), value in ours.dropna().items():
        sel = v[(v["table"] == table) & (v["dataset"] == dataset)]
        assert value == pytest.approx((sel["mean_abs_delta"] * sel["compared"]).sum() / sel["compared"].sum())
    far = m.furthest_cell(cells)
    by_hand = max((abs(d), i) for i, d in cells["delta"].dropna().items())
    assert abs(far["delta"]) == by_hand[0] and far.name == by_hand[1]
    compared = [r for r in cells.itertuples() if r.paper == r.paper]  # not NaN: a paper value to compare with
    assert m.share_above(cells) == pytest.approx(sum(r.value > r.paper for r in compared) / len(compared))


def check_07(m, ctx):
    curves = pd.read_csv(RESULTS / "tables" / "cmu_gap_curves.csv")
    gap = m.generalization_gap(curves)
    assert len(gap) >= 2 and gap.notna().all().all()
    label = gap.index[0]
    mine = curves[(curves.label == label) & (curves.action == "average")]
    last = mine[mine.iteration == mine.iteration.max()].set_index("split")["value"]
    assert gap.loc[label, "last snapshot"] == pytest.approx(last["val"] - last["train"])
    assert (gap["last snapshot"].diff().dropna() >= 0).all()  # sorted as it says
    path = RESULTS / "predictions" / "table1a" / "cmu_walking_seed0.npz"
    split = m.split_columns(path)
    assert split["every column"] == pytest.approx(rescore(path)["MoF25"])
    assert split["first 96"] == pytest.approx(rescore(path, columns=96)["MoF25"])
    table = pd.read_csv(RESULTS / "tables" / "table1a.csv")
    printed = table[(table.dataset == "cmu") & (table.action == "walking") & (table.protocol == "srnn8")
                    & (table.metric == "MoF25") & (table.method == "SkelNet (ours)")
                    & (table.seed.astype(str) == "0")]["value"]  # the file is seed 0's
    assert split["every column"] == pytest.approx(printed.iloc[0], abs=1e-5)
    assert 0 < split["the rest"] and split["largest residual"] < 1e-9
    # a mean of roots: below the sum of the parts' means, above either part's
    assert max(split["first 96"], split["the rest"]) <= split["every column"] < split["first 96"] + split["the rest"]


def check_08(m, ctx):
    picked = m.choose_on_test(ctx, "h36m")
    from skelrepro.models.nearest import choose
    assert picked["validation choice"] == choose(m.grid_table(ctx, "h36m")).label()
    assert picked["its test MoF (optimistic)"] <= picked["its test MoF"]
    observed = np.random.default_rng(0).normal(size=(3, 50, 4))
    assert m.short_from_long(observed) == 0.0


def check_09(m, ctx):
    d = m.degradation(ctx, "h36m").pivot(index="noise", columns="method", values="MoF25")
    assert (d.diff().dropna() > 0).all().all()  # both get worse as the noise grows
    clean = np.mean([evaluate(eval_data("h36m", ctx.root, a), a, "srnn8", 25, zero_velocity).summary()["MoF25"]
                     for a in ctx.avail["h36m"]])
    assert d.loc[0.0, "zero-velocity"] == pytest.approx(clean)
    measured, computed = m.noise_in_radians(ctx, "h36m", "walking")
    assert measured == pytest.approx(computed, rel=0.02)
    data = eval_data("h36m", ctx.root, "walking")
    assert computed == pytest.approx(0.1 * float(np.mean(np.asarray(data.std)[data.used])))


CHECKS = {"ex01_data": check_01, "ex02_skelnet": check_02, "ex03_robustness": check_03,
          "ex04_skeltnet": check_04, "ex05_ablations": check_05, "ex06_summary": check_06,
          "ex07_cmu_gap": check_07, "ex08_baselines": check_08, "ex09_baselines_noise": check_09}


@pytest.mark.parametrize("name", CHECKS)
def test_a_solution_gives_what_its_exercise_says(name, request):
    arg = request.getfixturevalue("committed_cells" if name == "ex06_summary" else "ctx")
    CHECKS[name](solutions(name), arg)


# ---------------------------------------------------------------- breaking each on purpose
def _shift(column, by=0.05):
    return lambda out: out.assign(**{column: out[column] + by})


def _add(key, by=0.05):
    return lambda out: {**out, key: out[key] + by}


def _halved(key):
    def halve(row: pd.Series) -> pd.Series:
        row = row.copy()
        row[key] = row[key] / 2
        return row
    return halve


# (solution module, function, what the break does to its output)
BREAKS = [
    ("ex01_data", "eight_window_spread", _shift("MoF25")),
    ("ex01_data", "kept_dims_matter", _add("error")),
    ("ex02_skelnet", "residual_at_init", lambda o: {"skelnet": o["no_residual"], "no_residual": o["skelnet"]}),
    ("ex02_skelnet", "paper_width_parameters", lambda o: (o[0] + 54, o[1])),  # the shared bias forgotten
    ("ex03_robustness", "two_readings", lambda o: o.assign(  # sigma = the value squared
        std=np.where(o.reading == "variance", o.level ** 2, o.level))),
    ("ex03_robustness", "noise_draws", lambda o: {**o, "fresh": [o["official"]] * len(o["fresh"])}),
    ("ex04_skeltnet", "frame_products", lambda o: {**o, "multiply-adds": o["multiply-adds"] // 16}),  # one window
    ("ex04_skeltnet", "merge_by_averaging", lambda o: o + 0.1),
    ("ex05_ablations", "interval_width", _shift("difference")),
    ("ex05_ablations", "rows_ahead_of_zero_velocity", lambda o: o.assign(ahead=-o["ahead"])),
    ("ex06_summary", "mean_abs_delta", lambda o: o * 1.1),
    ("ex06_summary", "furthest_cell", _halved("delta")),
    ("ex06_summary", "share_above", lambda o: 1 - o),
    ("ex07_cmu_gap", "generalization_gap", lambda o: o.assign(**{"last snapshot": o["first snapshot"]})),
    ("ex07_cmu_gap", "split_columns", lambda o: {**o, "the rest": o["every column"] - o["first 96"]}),
    ("ex08_baselines", "choose_on_test", lambda o: {**o, "validation choice": "k=99, match=1"}),
    ("ex08_baselines", "short_from_long", lambda o: o + 1e-3),
    ("ex09_baselines_noise", "degradation", lambda o: o.assign(MoF25=o["MoF25"][::-1].to_numpy())),
    ("ex09_baselines_noise", "noise_in_radians", lambda o: (o[0], o[1] * 1.5)),
]


@pytest.mark.slow
@pytest.mark.parametrize("name,function,broken", BREAKS, ids=[f"{n}.{f}" for n, f, _ in BREAKS])
def test_a_broken_solution_fails_its_check(name, function, broken, request):
    m = solutions(name)
    right = getattr(m, function)
    setattr(m, function, lambda *a, **k: broken(right(*a, **k)))
    arg = request.getfixturevalue("committed_cells" if name == "ex06_summary" else "ctx")
    with pytest.raises(AssertionError):
        CHECKS[name](m, arg)
