"""Class mode: once the notebooks have filled a results store, every one of them runs from
it alone, with no data and an empty run cache, trains nothing, and writes the same tables.

It reads the store the notebooks nbval runs in this session wrote (build/smoke): the suite
runs it after them, on their worker (``after_notebooks``, conftest.py); run alone, it skips."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from skelrepro.reporting.provenance import REPO

BUILT = REPO / "build" / "smoke"
# 06 runs last in the runner's order and before 07-09 in nbval's (alphabetical): its two
# tables summarize different sets of tables, so they are not compared
READ_DIFFERENT_INPUTS = {"claims.csv", "summary_verdicts.csv"}


@pytest.mark.slow
@pytest.mark.after_notebooks
def test_every_notebook_runs_from_the_store_alone_and_trains_nothing(tmp_path):
    if not (BUILT / "store").is_dir() or not (BUILT / "tables" / "table3.csv").is_file():
        pytest.skip("the notebooks have not run in this session (they fill build/smoke): run the whole suite")
    out, cache = tmp_path / "smoke", tmp_path / "cache"
    shutil.copytree(BUILT, out, ignore=shutil.ignore_patterns("executed"))
    before = {p.name: p.read_bytes() for p in (out / "tables").glob("*.csv")}
    subprocess.run([sys.executable, "-m", "skelrepro.reproduce", "--profile", "smoke", "--no-data",
                    "--out", str(out)], cwd=REPO, env={**os.environ, "SKELREPRO_CACHE": str(cache)}, check=True)
    assert not (cache / "runs").exists(), "a notebook trained or looked for weights"
    ran = sorted(p.stem for p in (out / "executed").glob("*.ipynb"))
    assert len(ran) == 9, ran
    after = {p.name: p.read_bytes() for p in (out / "tables").glob("*.csv")}
    changed = [n for n in before if n not in READ_DIFFERENT_INPUTS and after.get(n) != before[n]]
    assert not changed, f"tables that differ from the store alone: {changed}"
