"""Notebook 07: the CMU gap."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from skelrepro.reporting.export import rescore


def generalization_gap(curves: pd.DataFrame) -> pd.DataFrame:
    """Exercise 7.1: for each configuration, validation minus training MoF25 (action
    "average") at its first and last snapshot: over-fitting shows as a gap that grows."""
    avg = curves[(curves["action"] == "average") & curves["iteration"].notna()]
    out = {}
    for name, pick in (("first snapshot", "min"), ("last snapshot", "max")):
        at = avg[avg["iteration"] == avg.groupby("label")["iteration"].transform(pick)]
        wide = at.pivot_table(index="label", columns="split", values="value")
        out[name] = wide["val"] - wide["train"]
    gap = pd.DataFrame(out)
    gap["growth"] = gap["last snapshot"] - gap["first snapshot"]
    return gap.sort_values("last snapshot")


def first_96_columns(folder: str | Path) -> pd.DataFrame:
    """Exercise 7.2: every exported CMU prediction re-scored on all 117 columns and on the
    first 96 only (what the official loader reads): fewer dims, never more error."""
    rows = []
    for path in sorted(Path(folder).glob("cmu_*.npz")):
        every, cut = rescore(path), rescore(path, columns=96)
        metric = next(k for k in every if k.startswith("MoF"))
        rows.append({"file": path.name, "every column": every[metric], "first 96": cut[metric]})
    return pd.DataFrame(rows)
