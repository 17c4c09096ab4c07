"""The figures' readability: legends off the data, titles clear of panel titles, axis labels
from the data, distinct styles for distinct rows, a saved path that displays plainly."""
from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from skelrepro.reporting import plots  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _extents(fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]
    return renderer, [ax for ax in fig.axes if ax.axison], legends


def _assert_legends_off_the_axes(fig):
    renderer, axes, legends = _extents(fig)
    assert legends
    for legend, ax in itertools.product(legends, axes):
        assert not legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))


def _logs():
    rng = np.random.default_rng(0)
    it = np.arange(0, 2000, 100)
    names = [f"h36m/{a} T={t}" for t in (25, 10) for a in
             ("walking", "eating", "smoking", "greeting", "phoning", "posing", "purchases", "sitting",
              "takingphoto", "walkingdog", "walkingtogether")]
    names += ["cmu/all T=25", "cmu/walking T=25", "cmu/all T=10"]
    return {n: pd.DataFrame({"iteration": it, "mse": rng.uniform(0.1, 1.0, len(it))}) for n in names}


def test_training_curves_are_small_multiples_one_panel_per_run():
    logs = _logs()
    fig = plots.plot_training_curves(logs, title="training MSE")
    shown = [ax for ax in fig.axes if ax.axison]
    assert len(shown) == len(logs)  # one panel per run, each with its two lines
    assert all(len(ax.get_lines()) == 2 for ax in shown)
    assert [ax.get_title() for ax in shown][:3] == ["walking", "eating", "smoking"]
    assert shown[0].get_ylabel().startswith("h36m, T=25 (long-term)")
    assert shown[6].get_ylabel() == ""  # the group's second row: named once
    assert shown[11].get_ylabel().startswith("h36m, T=10 (short-term)")
    assert all(ax.get_yscale() == "log" for ax in shown)
    assert all(ax.get_legend() is None for ax in shown)


def _split_curve(metric: str | None) -> pd.DataFrame:
    rows = [dict(label=label, split=split, iteration=it, action="average", value=v)
            for split in ("train", "val") for label, it, v in
            (("RRNN (walking)", 250, 0.9), ("RRNN (walking)", 500, 0.8), ("zero-velocity", None, 1.0))]
    df = pd.DataFrame(rows)
    return df if metric is None else df.assign(metric=metric)


def test_split_curves_take_their_axis_label_from_the_metric_column():
    fig = plots.plot_split_curves(_split_curve("MoF10"), "zero-velocity", title="RRNN")
    assert [ax.get_ylabel() for ax in fig.axes] == ["MoF10 (rad), training", "MoF10 (rad), validation"]
    assert not any("long-term" in ax.get_ylabel() for ax in fig.axes)
    fig = plots.plot_split_curves(_split_curve(None), "zero-velocity", metric="MoF25")
    assert fig.axes[1].get_ylabel() == "MoF25 (rad), validation"
    fig = plots.plot_split_curves(_split_curve(None), "zero-velocity")  # says no more than it knows
    assert fig.axes[1].get_ylabel() == "MoF (rad), validation"


def _part_curves(methods=("SkelNet", "w/o branches")):
    parts = ["complete", "right_leg", "left_leg", "torso", "left_arm", "right_arm"]
    return {m: {p: np.linspace(0.1, 1.0 + i, 25) for p in parts} for i, m in enumerate(methods)}


@pytest.mark.parametrize("grid", [False, True])
def test_figure2_title_clears_the_column_titles_and_its_legend_the_curves(grid):
    title = "long-term eating, per-part Euler error (srnn8)"
    if grid:
        fig = plots.plot_part_grid({a: _part_curves() for a in ("walking", "eating", "smoking")}, title=title)
    else:
        fig = plots.plot_part_curves(_part_curves(), title=title)
    renderer, axes, _ = _extents(fig)
    suptitle = fig._suptitle.get_window_extent(renderer)
    for ax in axes:
        assert not suptitle.overlaps(ax.title.get_window_extent(renderer))
        assert not suptitle.overlaps(ax.get_window_extent(renderer))
    _assert_legends_off_the_axes(fig)


def test_row_styles_never_repeat():
    styles = plots.row_styles(f"row {i}" for i in range(40))
    looks = {(s["color"], s["marker"], s["linestyle"]) for s in styles.values()}
    assert len(looks) == 40
    assert "#7f7f7f" not in {s["color"] for s in styles.values()}  # grey: the references


def test_ablation_rows_and_summary_groups_each_look_different():
    rows = [f"variant {i}" for i in range(12)]
    table = pd.DataFrame([dict(dataset=d, row=r, iteration=it, average=1.2 + 0.001 * i + 0.01 * k)
                          for d in ("h36m", "cmu") for i, r in enumerate(rows) for k, it in enumerate((1000, 2000))]
                         + [dict(dataset=d, row="zero-velocity (reference)", iteration=1000, average=1.3)
                            for d in ("h36m", "cmu")])
    fig = plots.plot_convergence(table, title="Table 3 rows over training")
    for ax in fig.axes:
        looks = [(line.get_color(), line.get_marker(), line.get_linestyle()) for line in ax.get_lines()
                 if line.get_label() in rows]
        assert len(looks) == 12 and len(set(looks)) == 12
    groups = [f"method {i}" for i in range(12)]
    cells = pd.DataFrame([dict(dataset=d, group=g, paper=0.5 + 0.1 * i, value=0.55 + 0.1 * i)
                          for d in ("h36m", "cmu") for i, g in enumerate(groups)])
    fig = plots.plot_cells(cells, "Every published cell")
    for ax in fig.axes:
        looks = {(tuple(np.round(c.get_facecolor()[0][:3], 3)), c.get_paths()[0].vertices.tobytes())
                 for c in ax.collections}
        assert len(looks) == 12
    _assert_legends_off_the_axes(fig)


def test_noise_methods_without_a_paper_colour_get_colours_of_their_own():
    curves = pd.DataFrame([dict(dataset="h36m", method=m, level=lv, value=1.0 + lv)
                           for m in ("CSS (ours)", "nearest neighbour (ours)", "another (ours)", "zero-velocity")
                           for lv in (0.0, 0.1)])
    fig = plots.plot_noise(curves, {"h36m": {"CSS": {0.1: 1.2}, "RRNN": {0.1: 1.6}}})
    colours = {line.get_label(): matplotlib.colors.to_hex(line.get_color()) for line in fig.axes[0].get_lines()}
    assert colours["CSS (ours)"] == colours["CSS (paper)"]  # ours beside the paper's row
    others = [colours[m] for m in ("nearest neighbour (ours)", "another (ours)", "zero-velocity", "RRNN (paper)",
                                   "CSS (ours)")]
    assert len(set(others)) == len(others)
    _assert_legends_off_the_axes(fig)


def test_a_saved_figure_is_shown_as_its_plain_path_and_drawn_the_same_twice(tmp_path):
    paths, data = [], []
    for _ in range(2):
        fig = plots.plot_part_curves(_part_curves(), title="figure 2")
        paths.append(plots.save(fig, tmp_path, "figure2"))
        data.append((tmp_path / "figures" / "figure2.png").read_bytes())
        plt.close(fig)
    assert "PosixPath" not in repr(paths[0]) and repr(paths[0]).endswith("figures/figure2.png")
    assert paths[0].name == "figure2.png" and data[0] == data[1]


def test_bar_chart_legends_sit_beside_the_bars():
    spread = pd.DataFrame([dict(dataset=d, protocol=p, action=a, metric="MoF25", value=1.0 + 0.1 * i)
                           for d in ("h36m", "cmu") for p in ("srnn8", "win256")
                           for i, a in enumerate(("walking", "eating", "average"))])
    _assert_legends_off_the_axes(plots.plot_protocol_spread(spread, "MoF25", title="zero-velocity"))
    weights = pd.DataFrame([dict(dataset="h36m", action=a, t_out=10, w_s=0.85, w_t=0.1)
                            for a in ("walking", "eating", "smoking")])
    _assert_legends_off_the_axes(plots.plot_merge_weights(weights, "Merging network"))


def test_zero_velocity_is_drawn_as_the_grey_reference_in_the_part_and_horizon_figures():
    fig = plots.plot_part_curves(_part_curves(("SkelNet", "w/o branches", "zero-velocity")))
    lines = {l.get_label(): l for l in fig.axes[0].get_lines()}
    assert lines["zero-velocity"].get_color() == "0.5" and lines["zero-velocity"].get_linestyle() == ":"
    assert lines["SkelNet"].get_color() != "0.5" != lines["w/o branches"].get_color()
    curves = pd.DataFrame([dict(dataset="h36m", method=m, ms=ms, error=e)
                           for m in ("SkelNet (ours)", "zero-velocity") for ms, e in ((40, 0.2), (80, 0.3))])
    fig = plots.plot_horizon(curves)
    assert {l.get_label(): l.get_color() for l in fig.axes[0].get_lines()}["zero-velocity"] == "0.5"
