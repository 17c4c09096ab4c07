"""What the committed results/ gives a reader."""
from __future__ import annotations

from pathlib import Path

import pytest

EXECUTED = sorted((Path(__file__).resolve().parents[1] / "results" / "executed").glob("*.ipynb"))


@pytest.mark.parametrize("path", EXECUTED, ids=[p.stem for p in EXECUTED])
def test_an_executed_notebook_stays_small_enough_to_open_anywhere(path):
    assert path.stat().st_size < 2 * 1024 * 1024, f"{path.name}: {path.stat().st_size / 1e6:.1f} MB"
