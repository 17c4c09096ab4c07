"""Notebook 06: every table against the paper."""
from __future__ import annotations

import pandas as pd

from skelrepro.analysis import summary


def mean_abs_delta(cells: pd.DataFrame) -> pd.Series:
    """Exercise 6.1: mean |ours - paper| per table and dataset, from the cells alone (the
    summary's verdicts report the same numbers per method)."""
    return cells.assign(gap=cells["delta"].abs()).groupby(["table", "dataset"])["gap"].mean()


def furthest_cell(cells: pd.DataFrame) -> pd.Series:
    """Exercise 6.2: the published cell we are furthest from, and on which side."""
    return cells.loc[cells["delta"].abs().idxmax()]


def share_above(cells: pd.DataFrame) -> float:
    """Exercise 6.2: the share of the compared cells where ours is above the paper's (more
    error: delta > 0)."""
    compared = cells["delta"].dropna()
    return float((compared > 0).mean())


def cells_of(out_dir) -> pd.DataFrame:
    """What the notebook computes: every measured number with a published counterpart."""
    found, _ = summary.load(out_dir)
    return summary.cells(found)
