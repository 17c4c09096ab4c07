"""The exercises' check cells (notebooks/check.py): every exercise ends with one; a check
waits while ``answer`` is None, calls the solution's answer right, calls a wrong answer
wrong with a hint that does not give the expected number away, and turns a malformed
answer into a hint instead of an error."""
from __future__ import annotations

import importlib.util
import json
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skelrepro.experiments.context import context

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"


def _module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # a dataclass looks its module up while it is being built
    spec.loader.exec_module(module)
    return module


check = _module(REPO / "notebooks" / "check.py", "exercise_check")


def _exercise_cells():
    """(notebook, exercise, the exercise's code cell, the cell after it) for every exercise."""
    for nb in sorted((REPO / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        cells = json.loads(nb.read_text())["cells"]
        for i, cell in enumerate(cells):
            found = re.match(r"\*\*Exercise (\d+\.\d+)\.\*\*", "".join(cell["source"]))
            if found:
                yield nb.name, found.group(1), "".join(cells[i + 1]["source"]), "".join(cells[i + 2]["source"])


def test_every_exercise_of_every_notebook_ends_with_its_check_cell():
    seen = []
    for nb, name, work, after in _exercise_cells():
        assert re.search(r"^answer = None", work, re.M), (nb, name, "the exercise cell starts answer at None")
        assert f"check.ex_{name.replace('.', '_')}(answer" in after, (nb, name, after)
        seen.append(name)
    assert sorted(seen) == sorted(check.EXERCISES), "one check per exercise, no more"


def test_the_check_module_is_imported_before_the_first_check():
    for nb in sorted((REPO / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        sources = ["".join(c["source"]) for c in json.loads(nb.read_text())["cells"] if c["cell_type"] == "code"]
        first = next(i for i, s in enumerate(sources) if "check.ex_" in s)
        assert any(re.search(r"^import check\b", s, re.M) for s in sources[:first]), nb.name


@pytest.mark.parametrize("name", list(check.EXERCISES))
def test_a_check_waits_while_there_is_no_answer(name):
    verdict = check.EXERCISES[name](None)  # costs nothing: the arguments are not even needed
    assert verdict.right is None and "answer" in verdict.says
    assert "Waiting" in verdict._repr_markdown_()


# ---------------------------------------------------------------- right, wrong, malformed
@pytest.fixture(scope="module")
def ctx(synthetic_root):
    return context("smoke", str(synthetic_root))


@pytest.fixture(scope="module")
def committed_cells(tmp_path_factory):
    """Notebook 06's cells, from the committed tables that carry the paper's columns."""
    from skelrepro.analysis import summary
    out = tmp_path_factory.mktemp("committed")
    (out / "tables").mkdir()
    for f in sorted((RESULTS / "tables").glob("*.csv")):
        if "paper_published" in pd.read_csv(f, nrows=0).columns:
            shutil.copy(f, out / "tables" / f.name)
    found, _ = summary.load(out)
    return summary.cells(found)


def _arguments(name, ctx, cells):
    """What each notebook's check cell passes after ``answer``."""
    return {
        "1.1": (ctx,), "1.2": (ctx,), "2.1": (), "2.2": (), "3.1": (ctx,), "3.2": (ctx,),
        "4.1": (), "4.2": (), "5.1": (ctx,), "5.2": (pd.read_csv(RESULTS / "tables" / "table3.csv"),),
        "6.1": (cells,), "6.2": (cells,), "7.1": (pd.read_csv(RESULTS / "tables" / "cmu_gap_curves.csv"),),
        "7.2": (RESULTS / "predictions" / "table1a" / "cmu_walking_seed0.npz",),
        "8.1": (ctx,), "8.2": (), "9.1": (ctx,), "9.2": (ctx,),
    }[name]


def _with(d, **changes):
    return {**d, **{k.replace("_", " "): v for k, v in changes.items()}}


# answers a student could plausibly give instead: each must be called wrong
WRONG = {
    "1.1": lambda w: [{**w, "rank": w["rank"] + 1}, {**w, "range": w["range"] * 1.1}],
    "1.2": lambda w: [{**w, "error": w["error"] + 0.05}, {**w, "scored": w["error"]},
                      {**w, "unscored": w["error"] + 0.1}],
    "2.1": lambda w: [{"skelnet": w["no_residual"], "no_residual": w["skelnet"]}],
    "2.2": lambda w: [w - 54, w + 54 * 5],
    "3.1": lambda w: [w.assign(std=np.where(w.reading == "variance", w.level ** 2, w.level)),
                      w.assign(MoF25=w.MoF25 + 0.05)],
    "3.2": lambda w: [{**w, "identical": False}, {**w, "official": w["official"] + 0.05},
                      {**w, "fresh": [w["official"]] * 5}],
    "4.1": lambda w: [{**w, 1024: {**w[1024], "multiply-adds": w[1024]["multiply-adds"] // 16}},
                      {**w, 512: {**w[512], "GRU share": w[512]["GRU share"] + 0.05}}],
    "4.2": lambda w: [0.1],
    "5.1": lambda w: [{**w, "srnn8": w["srnn8"] * 1.1}],
    "5.2": lambda w: [-w, w + 0.01],
    "6.1": lambda w: [w * 1.1],
    "6.2": lambda w: [{**w, "delta": -w["delta"]}, {**w, "share above": w["share above"] + 0.1},
                      {**w, "delta": w["delta"] / 2}],
    "7.1": lambda w: [w.assign(**{"last snapshot": w["first snapshot"]})],
    "7.2": lambda w: [_with(w, the_rest=w["every column"] - w["first 96"]), _with(w, first_96=w["every column"])],
    "8.1": lambda w: [{**w, "validation choice": (99, 1)},
                      {**w, "its test MoF (optimistic)": w["its test MoF (optimistic)"] + 0.05}],
    "8.2": lambda w: [1e-3],
    "9.1": lambda w: [w.assign(MoF25=w["MoF25"][::-1].to_numpy())],
    "9.2": lambda w: [(w[0], w[1] * 1.5), (w[0] * 1.1, w[1])],
}


def _numbers(value):
    """The expected answer's numbers, as a hint that gave them away would print them."""
    if isinstance(value, dict):
        for v in value.values():
            yield from _numbers(v)
    elif isinstance(value, (pd.DataFrame, pd.Series)):
        yield from (float(v) for v in np.ravel(value.select_dtypes("number").to_numpy()
                                                if isinstance(value, pd.DataFrame) else value.to_numpy()))
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _numbers(v)
    elif isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
        yield float(value)


def _printed(x: float) -> list[str]:
    if not np.isfinite(x) or (x == int(x) and abs(x) < 1000) or x in (0.1, 0.3, 0.5):
        return []  # small counts (16, 25, 96) and the noise levels are in the question itself
    return [f"{x:.3f}", f"{x:.4g}", f"{x:.2f}"] if x != int(x) else [str(int(x)), f"{int(x):,}"]


@pytest.mark.slow
@pytest.mark.parametrize("name", list(check.EXERCISES))
def test_a_check_calls_the_solution_right_and_a_wrong_answer_wrong(name, ctx, committed_cells):
    exercise = check.EXERCISES[name]
    args = _arguments(name, ctx, committed_cells)
    want = exercise.expected(*args)
    right = exercise(want, *args)
    assert right.right is True, right.says
    for wrong in WRONG[name](want):
        verdict = exercise(wrong, *args)
        assert verdict.right is False, (name, wrong)
        for x in _numbers(want):
            for text in _printed(x):
                assert text not in verdict.says, (name, "the hint gives the answer away", text)
    malformed = exercise("forty-two", *args)
    assert malformed.right is False and "should be" in malformed.says
