"""Notebook 07: the CMU gap."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from skelrepro.reporting.export import rescore


def generalization_gap(curves: pd.DataFrame) -> pd.DataFrame:
    """Exercise 7.1: for each configuration, validation minus training MoF25 at its last
    snapshot (action "average"): over-fitting shows as a gap that grows with training."""
    avg = curves[(curves["action"] == "average") & curves["iteration"].notna()]
    last = avg[avg["iteration"] == avg.groupby("label")["iteration"].transform("max")]
    wide = last.pivot_table(index="label", columns="split", values="value")
    return (wide["val"] - wide["train"]).rename("validation - training").sort_values().to_frame()


def first_96_columns(folder: str | Path) -> pd.DataFrame:
    """Exercise 7.2: every exported CMU prediction re-scored on all 117 columns and on the
    first 96 only (what the official loader reads): fewer dims, never more error."""
    rows = []
    for path in sorted(Path(folder).glob("cmu_*.npz")):
        every, cut = rescore(path), rescore(path, columns=96)
        metric = next(k for k in every if k.startswith("MoF"))
        rows.append({"file": path.name, "every column": every[metric], "first 96": cut[metric]})
    return pd.DataFrame(rows)
