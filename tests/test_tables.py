"""The paper's numbers in two labelled columns, and deltas that compare like with like."""
import numpy as np

from skelrepro.reporting.tables import attach_paper, summary_rows, to_markdown, with_aggregates


def _table(actions, values, table="table1a", metric="MoF25", dataset="h36m"):
    rows = []
    for a, v in zip(actions, values):
        rows += summary_rows(dataset, "srnn8", "SkelNet (ours)", a, {metric: v}, 25, 8)
    return attach_paper(with_aggregates(rows), table, {"SkelNet (ours)": "SkelNet"})


def test_an_average_is_compared_over_our_actions_and_the_printed_one_is_shown_beside():
    # the paper's SkelNet, Table 1(a): walking 0.69, eating 0.77; it prints 1.17 over 15 actions
    df = _table(["walking", "eating"], [0.70, 0.80]).set_index("action")
    assert df.loc["walking", "paper_published"] == 0.69 and np.isnan(df.loc["walking", "paper_our_actions"])
    assert abs(df.loc["walking", "delta"] - 0.01) < 1e-12
    assert df.loc["average", "paper_published"] == 1.17
    assert abs(df.loc["average", "paper_our_actions"] - 0.73) < 1e-12
    assert abs(df.loc["average", "delta"] - (0.75 - 0.73)) < 1e-12  # not 0.75 - 1.17
    md = to_markdown(df.reset_index(), "t")
    assert "| average | 0.750 (0.73; printed 1.17) |" in md


def test_a_printed_average_without_per_action_numbers_gets_no_delta():
    # Table 3 prints only all-action averages: shown, never subtracted from ours
    rows = []
    for a, v in (("walking", 1.0), ("eating", 1.2)):
        rows += summary_rows("h36m", "srnn8", "full", a, {"MoF25": v}, 25, 8)
    df = attach_paper(with_aggregates(rows), "table3", {"full": "full"}).set_index("action")
    assert df.loc["average", "paper_published"] == 1.17
    assert np.isnan(df.loc["average", "paper_our_actions"]) and np.isnan(df.loc["average", "delta"])
    assert "| average | 1.100 (printed 1.17) |" in to_markdown(df.reset_index(), "t")


def test_256_windows_and_synthetic_data_get_no_paper_number():
    rows = summary_rows("h36m", "win256", "SkelNet (ours)", "walking", {"MoF25": 0.7}, 25, 256)
    df = attach_paper(with_aggregates(rows), "table1a", {"SkelNet (ours)": "SkelNet"})
    assert df[["paper_published", "paper_our_actions", "delta"]].isna().all().all()
    df = _table(["walking"], [0.7]).pipe(lambda d: d)  # real data, srnn8: has one
    assert df["paper_published"].notna().any()
    rows = summary_rows("h36m", "srnn8", "SkelNet (ours)", "walking", {"MoF25": 0.7}, 25, 8)
    df = attach_paper(with_aggregates(rows), "table1a", {"SkelNet (ours)": "SkelNet"}, real_data=False)
    assert df["paper_published"].isna().all()


def test_a_method_behind_zero_velocity_is_labelled_in_the_table():
    from skelrepro.reporting.tables import wide
    rows = []
    for method, values in (("SkelNet (ours)", (0.9, 1.1)), ("zero-velocity", (1.0, 1.0)),
                           ("RRNN (ours)", (0.8, 0.9))):
        for a, v in zip(("walking", "eating"), values):
            rows += summary_rows("h36m", "srnn8", method, a, {"MoF25": v}, 25, 8)
    df = attach_paper(with_aggregates(rows), "table1a", {})
    md = to_markdown(df, "t")
    assert "**SkelNet (ours) is not ahead of zero-velocity** (MoF25 average 1.000 against 1.000 on the same actions)" in md
    assert "RRNN (ours) is not ahead" not in md
    view = wide(df, "h36m")
    assert view.loc["ahead of zero-velocity?", ("SkelNet (ours)", "MoF25")] == "NO"
    assert view.loc["ahead of zero-velocity?", ("RRNN (ours)", "MoF25")] == ""


def test_a_method_on_fewer_actions_is_held_against_zero_velocity_on_those_actions():
    # CMU's per-action models skip an action: over their two actions they are ahead of
    # zero-velocity (1.0 against 1.1), though above its three-action average (0.9)
    rows = []
    for method, values in (("SkelNet per-action (ours)", (1.0, 1.0, None)),
                           ("zero-velocity", (1.1, 1.1, 0.5))):
        for a, v in zip(("walking", "running", "washwindow"), values):
            if v is not None:
                rows += summary_rows("cmu", "srnn8", method, a, {"MoF25": v}, 25, 8)
    df = attach_paper(with_aggregates(rows), "table1a", {})
    assert "not ahead" not in to_markdown(df, "t")
    rows += summary_rows("cmu", "srnn8", "SkelNet per-action (ours)", "washwindow", {"MoF25": 2.0}, 25, 8)
    df = attach_paper(with_aggregates([r for r in rows if r["action"] not in ("average", "std")]), "table1a", {})
    assert "**SkelNet per-action (ours) is not ahead of zero-velocity**" in to_markdown(df, "t")


def test_each_reading_is_held_against_its_own_zero_velocity():
    # Table 4 holds two readings of the noise, each with its own zero-velocity: SkelNet's std
    # reading is behind its zero-velocity (1.30 vs 1.25), though ahead of the variance one's
    rows = []
    for method, v in (("SkelNet (ours)", 1.30), ("zero-velocity", 1.25),
                      ("SkelNet (ours, value read as variance)", 1.40),
                      ("zero-velocity (value read as variance)", 1.45)):
        for a in ("walking", "eating"):
            rows += summary_rows("h36m", "srnn8", method, a, {"noise 0.1": v}, 25, 8)
    md = to_markdown(attach_paper(with_aggregates(rows), "table4", {}), "t")
    assert "**SkelNet (ours) is not ahead of zero-velocity** (noise 0.1 average 1.300 against 1.250 on the same actions)" in md
    assert "variance) is not ahead" not in md
