"""``train --plan``: what a profile's training costs, the run cache's progress subtracted."""
from __future__ import annotations

import json

import pytest

from skelrepro.__main__ import main
from skelrepro.data.manifest import data_id
from skelrepro.experiments.context import context
from skelrepro.experiments.cost import cost_table, load_speeds
from skelrepro.experiments.plan import TABLES


@pytest.fixture(autouse=True)
def out(tmp_path, monkeypatch) -> str:
    """Each test's own run cache and results store."""
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache"))
    return str(tmp_path / "out")


def _plan(root, out, capsys) -> dict:
    assert main(["train", "--profile", "smoke", "--data", str(root), "--out", out,
                 "--plan", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    return {row["table"]: row for row in out["tables"]}


@pytest.mark.slow
def test_the_plan_prices_every_table_and_subtracts_what_the_cache_holds(synthetic_root, out, capsys):
    speeds = load_speeds()
    before = _plan(synthetic_root, out, capsys)
    assert set(before) == {*TABLES, "total (distinct runs)"}  # every job trains on the synthetic data
    curve = before["crnn_curve"]  # one C-RNN run, 10 iterations (smoke)
    assert (curve["runs"], curve["iterations"], curve["to train"]) == (1, 10, 10)
    assert curve["core-hours"] == round(10 * speeds.ms["crnn"]["10"] / 3.6e6, 2)
    total = before["total (distinct runs)"]
    assert total["to train"] == total["iterations"] <= sum(
        r["iterations"] for t, r in before.items() if t != "total (distinct runs)")  # shared runs once

    ctx = context("smoke", str(synthetic_root), out_dir=out)
    ctx.train("crnn_curve")
    capsys.readouterr()  # what training printed
    after = _plan(synthetic_root, out, capsys)
    assert after["crnn_curve"]["to train"] == 0
    assert after["total (distinct runs)"]["to train"] == total["to train"] - 10


@pytest.mark.slow
def test_a_run_halfway_counts_what_is_left(synthetic_root, out):
    ctx = context("smoke", str(synthetic_root), out_dir=out)
    (job,) = ctx.jobs_for("crnn_curve")
    ctx.train("crnn_curve")  # to its budget, 10
    longer = type(job)(job.table, job.runs, 25)
    row = cost_table([longer], data_id(synthetic_root), load_speeds()).iloc[0]
    assert row["to train"] == 15


def test_unreadable_speeds_say_how_to_measure_them(tmp_path):
    bad = tmp_path / "speeds.json"
    bad.write_text("{")
    with pytest.raises(ValueError, match="benchmarks/train_speed.py --save"):
        load_speeds(bad)
