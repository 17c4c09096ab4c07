"""Every exercise's solution (notebooks/solutions/) runs, and gives what its exercise says
it should: on the synthetic data, and on the committed results where it reads them."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skelrepro.experiments.context import context
from skelrepro.experiments.plan import NOISE_LEVELS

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
    import json
    for nb in sorted((REPO / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        module = solutions(f"ex{nb.stem}")
        text = "".join("".join(c["source"]) for c in json.loads(nb.read_text())["cells"])
        named = [n for n in dir(module) if f"solutions/ex{nb.stem}.py" in text and f"`{n}`" in text]
        assert text.count("**Exercise") >= 2, nb.name
        assert len(named) >= 2, (nb.name, named)


def test_01_the_paper_number_is_one_draw_of_32(ctx):
    from skelrepro.eval.evaluation import evaluate
    from skelrepro.experiments.evaldata import eval_data
    from skelrepro.models.zero_velocity import zero_velocity
    m = solutions("ex01_data")
    spread = m.eight_window_spread(ctx, "h36m", "walking")
    srnn8 = evaluate(eval_data("h36m", ctx.root, "walking"), "walking", "srnn8", 25, zero_velocity)
    assert len(spread) == 32
    assert spread["MoF25"].iloc[0] == pytest.approx(srnn8.summary()["MoF25"])  # set 0 = srnn8
    assert spread["MoF25"].std() > 0
    assert spread.loc[spread["MoF25"].idxmin(), "rank"] == 1 and spread["rank"].max() <= 32
    moved = m.kept_dims_matter(ctx, "h36m", "walking")
    assert moved["scored joint turned"] != moved["error"]
    assert np.isnan(moved["unscored joint turned"]) or moved["unscored joint turned"] == moved["error"]


def test_02_the_residual_starts_as_zero_velocity_and_the_formula_counts():
    m = solutions("ex02_skelnet")
    far = m.residual_at_init()
    assert far["skelnet"] < far["no_residual"]
    formula, counted = m.paper_width_parameters()
    assert formula == counted


def test_03_the_variance_reading_is_noisier_and_the_test_noise_fixed(ctx):
    m = solutions("ex03_robustness")
    t = m.two_readings(ctx, "h36m", "walking").pivot(index="level", columns="reading", values="MoF25")
    assert list(t.index) == list(NOISE_LEVELS) and (t["variance"] > t["std"]).all()
    assert m.the_test_noise_is_fixed()


def test_04_the_formulas_count_and_averaging_is_a_merge():
    m = solutions("ex04_skeltnet")
    formula, counted, layers = m.crnn_parameters()
    assert formula == counted == sum(layers.values())
    assert max(layers, key=layers.get) == "GRU gates"
    assert m.merge_by_averaging() < 1e-6


def test_05_eight_windows_are_a_wide_interval(ctx):
    m = solutions("ex05_ablations")
    widths = m.interval_width(ctx, "h36m").set_index("protocol")["width"]
    assert widths["win256"] < widths["srnn8"]
    ahead = m.rows_ahead_of_zero_velocity(pd.read_csv(RESULTS / "tables" / "table3.csv"))
    assert set(ahead["dataset"]) == {"h36m", "cmu"} and ahead["ahead"].notna().all()


def test_06_the_cells_give_the_verdicts():
    from skelrepro.analysis import summary
    older = [f.stem for f in sorted((RESULTS / "tables").glob("*.csv"))
             if "paper" in (cols := pd.read_csv(f, nrows=0).columns) and "paper_published" not in cols]
    if older:  # a regeneration in pieces: the summary reads every table, and runs last
        pytest.skip(f"committed tables predate the two paper columns: {', '.join(older)}")
    m = solutions("ex06_summary")
    cells = m.cells_of(RESULTS)
    ours = m.mean_abs_delta(cells)
    v = summary.verdicts(cells)
    for (table, dataset), value in ours.dropna().items():
        sel = v[(v["table"] == table) & (v["dataset"] == dataset)]
        assert value == pytest.approx((sel["mean_abs_delta"] * sel["compared"]).sum() / sel["compared"].sum())
    far = m.furthest_cell(cells)
    assert abs(far["delta"]) == cells["delta"].abs().max()


def test_07_the_gap_and_the_96_columns():
    m = solutions("ex07_cmu_gap")
    gap = m.generalization_gap(pd.read_csv(RESULTS / "tables" / "cmu_gap_curves.csv"))
    assert len(gap) >= 2 and gap.notna().all().all()
    assert (gap["growth"] == gap["last snapshot"] - gap["first snapshot"]).all()
    cut = m.first_96_columns(RESULTS / "predictions" / "table1a")
    assert len(cut) and (cut["first 96"] <= cut["every column"] + 1e-12).all()


def test_08_picking_on_test_looks_better(ctx):
    m = solutions("ex08_baselines")
    picked = m.choose_on_test(ctx, "h36m")
    assert picked["its test MoF (optimistic)"] <= picked["its test MoF"]
    assert m.short_from_long(np.random.default_rng(0).normal(size=(3, 50, 4))) == 0.0


def test_09_noise_hurts_both_and_its_size_in_radians(ctx):
    m = solutions("ex09_baselines_noise")
    d = m.degradation(ctx, "h36m").pivot(index="noise", columns="method", values="MoF25")
    assert (d.diff().dropna() > 0).all().all()  # both get worse as the noise grows
    measured, computed = m.noise_in_radians(ctx, "h36m", "walking")
    assert measured == pytest.approx(computed, rel=0.02)
