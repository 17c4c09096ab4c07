"""The summary reads what the notebooks wrote: cells with a published counterpart only."""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.analysis import summary
from skelrepro.experiments.profiles import get_profile


def test_cells_and_layout(tmp_path):
    nan = np.nan
    rows = [dict(dataset="h36m", protocol="srnn8", method="SkelNet (ours)", action=a, metric="MoF25",
                 value=v, paper_published=p, paper_our_actions=q, delta=d)
            for a, v, p, q, d in (("walking", 0.75, 0.69, nan, 0.06), ("eating", 0.70, nan, nan, nan),
                                  ("average", 0.72, 0.80, 0.70, 0.02), ("std", 0.03, 0.3, 0.2, nan))]
    rows.append(dict(dataset="h36m", protocol="win256", method="SkelNet (ours)", action="walking",
                     metric="MoF25", value=0.8, paper_published=nan, paper_our_actions=nan, delta=nan))
    # a printed all-action average with no per-action numbers: a published cell, not compared
    rows.append(dict(dataset="cmu", protocol="srnn8", method="SkelNet (ours)", action="average",
                     metric="MoF25", value=0.9, paper_published=0.88, paper_our_actions=nan, delta=nan))
    (tmp_path / "tables").mkdir()
    pd.DataFrame(rows).to_csv(tmp_path / "tables" / "table1a.csv", index=False)
    found, missing = summary.load(tmp_path)
    assert list(found) == ["Table 1(a)"] and "table1b" in missing and "table1a" not in missing
    assert "table1a_skeltnet" in missing  # no profile given: every table is expected
    cpu_missing = summary.load(tmp_path, get_profile("cpu"))[1]
    assert "table1a_skeltnet" not in cpu_missing and "table1b" in cpu_missing  # cpu: Skel-TNet short-term only
    assert "table1a_skeltnet" in summary.load(tmp_path, get_profile("paper"))[1]
    c = summary.cells(found)
    assert sorted(c.action) == ["average", "average", "walking"]  # no std, no unpublished cell
    h36m = c[c.dataset == "h36m"].set_index("action")
    assert h36m.loc["average", "paper"] == 0.70 and h36m.loc["average", "published"] == 0.80
    v = summary.verdicts(c).set_index("dataset")
    assert v.loc["h36m", "published_cells"] == 2 and abs(v.loc["h36m", "mean_abs_delta"] - 0.04) < 1e-12
    assert v.loc["h36m", "within"] == 0.5  # 0.06 is not within 0.05, 0.02 is
    assert v.loc["cmu", "published_cells"] == 1 and v.loc["cmu", "compared"] == 0
    layout = summary.paper_layout(found["Table 1(a)"], "h36m")
    assert layout.loc["SkelNet (ours)", ("MoF25", "walking")] == "0.750 (0.69)"
    assert layout.loc["SkelNet (ours)", ("MoF25", "eating")] == "0.700"
    assert layout.loc["SkelNet (ours)", ("MoF25", "average")] == "0.720 (0.70; printed 0.80)"
    text = summary.verdict_text(c)
    assert "ours above the paper in 2 of 2" in text and "none compares like with like" in text


def test_a_table_of_both_horizons_gives_each_table_its_own(tmp_path):
    rows = [dict(dataset="cmu", protocol="srnn8", method="nearest neighbour (ours)", action="walking",
                 metric=m, value=v, paper_published=np.nan, paper_our_actions=np.nan, delta=np.nan, t_out=t)
            for m, v, t in (("MoF10", 0.4, 10), ("MoF25", 0.6, 25))]
    (tmp_path / "tables").mkdir()
    pd.DataFrame(rows).to_csv(tmp_path / "tables" / "table1_nearest.csv", index=False)
    found, _ = summary.load(tmp_path)
    assert list(found["Table 1(a)"].metric) == ["MoF25"] and list(found["Table 1(b)"].metric) == ["MoF10"]


def test_a_cell_of_a_model_behind_zero_velocity_is_flagged_and_drawn_hollow(tmp_path):
    from skelrepro.reporting import plots
    from skelrepro.reporting.tables import attach_paper, summary_rows, with_aggregates
    rows = []
    for method, values in (("SkelNet (ours)", (0.9, 1.1)), ("zero-velocity", (0.95, 1.0))):
        for a, v in zip(("walking", "eating"), values):
            rows += summary_rows("h36m", "srnn8", method, a, {"MoF25": v}, 25, 8)
    df = attach_paper(with_aggregates(rows), "table1a", {"SkelNet (ours)": "SkelNet"})
    (tmp_path / "tables").mkdir()
    df.to_csv(tmp_path / "tables" / "table1a.csv", index=False)
    c = summary.cells(summary.load(tmp_path)[0])
    assert len(c) and c["behind_zero_velocity"].all()  # 1.000 against zero-velocity's 0.975
    fig = plots.plot_cells(c, "t")
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "hollow: not ahead of zero-velocity (not a reproduction)" in labels
    hollow = [col for ax in fig.axes for col in ax.collections if len(col.get_offsets())]
    assert all(len(col.get_facecolors()) == 0 or col.get_facecolors()[:, 3].max() == 0 for col in hollow)
