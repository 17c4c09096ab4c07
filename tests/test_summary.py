"""The summary reads what the notebooks wrote: cells with a published counterpart only."""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.experiments import summary


def test_cells_and_layout(tmp_path):
    rows = [dict(dataset="h36m", protocol="srnn8", method="SkelNet (ours)", action=a, metric="MoF25",
                 value=v, paper=p, delta=v - p if p == p else np.nan)
            for a, v, p in (("walking", 0.75, 0.69), ("eating", 0.70, np.nan), ("average", 0.72, 0.70),
                            ("std", 0.03, 0.3))]
    rows.append(dict(dataset="h36m", protocol="win256", method="SkelNet (ours)", action="walking",
                     metric="MoF25", value=0.8, paper=np.nan, delta=np.nan))
    (tmp_path / "tables").mkdir()
    pd.DataFrame(rows).to_csv(tmp_path / "tables" / "table1a.csv", index=False)
    found, missing = summary.load(tmp_path)
    assert list(found) == ["Table 1(a)"] and "table1b" in missing and "table1a" not in missing
    c = summary.cells(found)
    assert sorted(c.action) == ["average", "walking"]  # no std, no cell without a paper number
    v = summary.verdicts(c)
    assert v.loc[0, "cells"] == 2 and abs(v.loc[0, "mean_abs_delta"] - 0.04) < 1e-12
    assert v.loc[0, "within"] == 0.5  # 0.06 is not within 0.05, 0.02 is
    layout = summary.paper_layout(found["Table 1(a)"], "h36m")
    assert layout.loc["SkelNet (ours)", ("MoF25", "walking")] == "0.750 (0.69)"
    assert layout.loc["SkelNet (ours)", ("MoF25", "eating")] == "0.700"
    assert "ours above the paper in 2 of 2" in summary.verdict_text(c)


def test_a_table_of_both_horizons_gives_each_table_its_own(tmp_path):
    rows = [dict(dataset="cmu", protocol="srnn8", method="nearest neighbour (ours)", action="walking",
                 metric=m, value=v, paper=np.nan, delta=np.nan, t_out=t)
            for m, v, t in (("MoF10", 0.4, 10), ("MoF25", 0.6, 25))]
    (tmp_path / "tables").mkdir()
    pd.DataFrame(rows).to_csv(tmp_path / "tables" / "table1_nearest.csv", index=False)
    found, _ = summary.load(tmp_path)
    assert list(found["Table 1(a)"].metric) == ["MoF25"] and list(found["Table 1(b)"].metric) == ["MoF10"]
