"""Notebook 07: the CMU gap."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skelrepro.data.specs import get_spec
from skelrepro.eval.metrics import euler_part_errors
from skelrepro.reporting.export import OFFICIAL_CMU_COLUMNS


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


def split_columns(path: str | Path, columns: int = OFFICIAL_CMU_COLUMNS) -> dict[str, float]:
    """Exercise 7.2: one exported CMU prediction's MoF on every column, on the first 96
    (what the official loader reads) and on the rest alone. A frame's error is the root of
    a sum of squares over the scored dims, so window by window e_all^2 = e_96^2 + e_rest^2
    ("largest residual" is how far from it); the MoF, a mean of roots, does not split so."""
    z = np.load(path)
    spec = get_spec(str(z["dataset"])).euler
    pred, target, observed = (z[k].astype(np.float64) for k in ("prediction", "ground_truth", "observed"))
    dims = np.arange(pred.shape[-1])
    every, first, rest = euler_part_errors(pred, target, spec, observed, [None, dims[:columns], dims[columns:]])
    return {"every column": float(every.mean()), "first 96": float(first.mean()), "the rest": float(rest.mean()),
            "largest residual": float(np.abs(every ** 2 - first ** 2 - rest ** 2).max())}
