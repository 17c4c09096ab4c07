"""Figures: skeletons coloured by body part, pose sequences, test windows, error curves."""
from __future__ import annotations

import re
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.colors import to_hex
from matplotlib.ticker import FuncFormatter

from skelrepro.data.parts import get_partition
from skelrepro.eval.kinematics import SKELETONS, Skeleton, forward_kinematics
from skelrepro.reporting.provenance import display_path

PART_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd"]

# Lines and points of distinct rows: ten qualitative colours without grey (grey marks the
# references: zero-velocity levels, the diagonal), combined with 7 markers (coprime with
# 10, so no (colour, marker) pair repeats before 70 rows) and, from the 11th row on, another
# line style: no two rows of a figure look the same.
PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
           "#8c564b", "#e377c2", "#bcbd22", "#17becf", "#000000"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X"]
LINESTYLES = ["-", "--", "-."]


def row_styles(labels) -> dict[str, dict]:
    """label -> matplotlib keywords (color, marker, linestyle), distinct for every label,
    in order of first appearance (the same label keeps its style across panels)."""
    out = {}
    for i, label in enumerate(dict.fromkeys(labels)):
        out[label] = {"color": PALETTE[i % len(PALETTE)], "marker": MARKERS[i % len(MARKERS)],
                      "linestyle": LINESTYLES[(i // len(PALETTE)) % len(LINESTYLES)]}
    return out


REFERENCE_STYLE = {"color": "0.5", "linestyle": ":", "marker": None}  # zero-velocity, drawn as a level


def line_styles(labels) -> dict[str, dict]:
    """``row_styles``, with zero-velocity in the references' grey: a curve a model must get
    under, not a competitor."""
    styles = row_styles(label for label in labels if not label.startswith("zero-velocity"))
    return {label: REFERENCE_STYLE if label.startswith("zero-velocity") else styles[label]
            for label in dict.fromkeys(labels)}


def _metric_label(df: pd.DataFrame, metric: str | None = None) -> str:
    """The metric a table's values are (its ``metric`` column, or ``metric`` given), for an
    axis label; "MoF" where neither says which."""
    if metric:
        return metric
    if "metric" in df:
        names = [str(m) for m in dict.fromkeys(df["metric"].dropna())]
        if names:
            return " / ".join(names)
    return "MoF"


def joint_parts(dataset: str) -> np.ndarray:
    """Index of the five-part group each joint belongs to (end joints inherit the parent's)."""
    skeleton = SKELETONS[dataset]
    part = get_partition(dataset, "five")
    owner = np.full(skeleton.n_joints, -1)
    for g in range(len(part.groups)):
        owner[part.metric_dims(g)[::3] // 3] = g
    owner[0] = 0  # the root travels with the first branch (global dims)
    for j, p in enumerate(skeleton.parents):
        if owner[j] < 0 and p >= 0:
            owner[j] = owner[p]
    return owner


def draw_pose(ax, positions: np.ndarray, skeleton: Skeleton, dataset: str | None = None,
              color: str | None = None, shift: float = 0.0, lw: float = 2.0) -> None:
    """Front view (x right, y up) of one pose (J, 3); bones coloured by body part."""
    owner = joint_parts(dataset) if dataset else None
    for p, j in skeleton.bones():
        c = color or (PART_COLORS[owner[j]] if owner is not None else "k")
        ax.plot(positions[[p, j], 0] + shift, positions[[p, j], 1], color=c, lw=lw,
                solid_capstyle="round")
    ax.set_aspect("equal")
    ax.axis("off")


def plot_parts(frame: np.ndarray, dataset: str, title: str = "") -> plt.Figure:
    """One pose with SkelNet's five body parts in colour and a legend."""
    skeleton = SKELETONS[dataset]
    fig, ax = plt.subplots(figsize=(3.5, 4.5))
    draw_pose(ax, forward_kinematics(frame, skeleton), skeleton, dataset)
    names = get_partition(dataset, "five").names
    for g, name in enumerate(names):
        ax.plot([], [], color=PART_COLORS[g], lw=3, label=name.replace("_", " "))
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False, fontsize=8)
    ax.set_title(title or f"{dataset}: the five SkelNet branches", fontsize=9)
    fig.tight_layout()
    return fig


def plot_sequence(frames: np.ndarray, dataset: str, every: int = 5, title: str = "",
                  predicted_from: int | None = None) -> plt.Figure:
    """A strip of poses every ``every`` frames; frames from ``predicted_from`` on in red."""
    skeleton = SKELETONS[dataset]
    pos = forward_kinematics(frames[::every], skeleton)
    width = np.ptp(pos[..., 0]) + 1e-9
    fig, ax = plt.subplots(figsize=(min(1.0 * len(pos), 14), 3))
    for i, p in enumerate(pos):
        predicted = predicted_from is not None and i * every >= predicted_from
        draw_pose(ax, p, skeleton, color="#d62728" if predicted else "#333333",
                  shift=i * width * 0.9, lw=1.5)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_windows(windows: list, lengths: dict, title: str = "") -> plt.Figure:
    """Where each protocol's test windows sit in the test sequences (a row per protocol
    and sequence). ``windows``: protocol.Windows objects; ``lengths``: seq id -> frames."""
    rows = [(w, seq) for w in windows for seq in lengths]
    fig, ax = plt.subplots(figsize=(8, 0.6 + 0.45 * len(rows)))
    for row, (w, seq) in enumerate(rows):
        ax.plot([0, lengths[seq]], [row, row], color="#cccccc", lw=7, solid_capstyle="butt")
        span = 50 + w.t_out
        for s, v in zip(w.seqs, w.starts):
            if s == seq:
                ax.plot([v, v + span], [row, row], color="#1f77b4", lw=7,
                        alpha=0.8 if len(w) <= 8 else 0.15, solid_capstyle="butt")
    ax.set_yticks(range(len(rows)), [f"{w.protocol}  {'/'.join(map(str, seq))}" for w, seq in rows],
                  fontsize=8)
    ax.set_xlabel("frame (25 fps)")
    ax.set_ylim(-0.7, len(rows) - 0.3)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_protocol_spread(df: pd.DataFrame, metric: str, title: str = "") -> plt.Figure:
    """Per action: the 8-window value next to the 256-window value of one metric."""
    sel = df[(df["metric"] == metric) & ~df["action"].isin(["average", "std"])]
    datasets = list(dict.fromkeys(sel["dataset"]))
    fig, axes = plt.subplots(1, len(datasets), figsize=(5 * len(datasets), 3.2), squeeze=False)
    for ax, dataset in zip(axes[0], datasets):
        d = sel[sel["dataset"] == dataset].pivot_table(index="action", columns="protocol",
                                                       values="value", sort=False)
        x = np.arange(len(d))
        for i, protocol in enumerate(d.columns):
            ax.bar(x + (i - 0.5) * 0.4, d[protocol], width=0.4, label=protocol)
        ax.set_xticks(x, d.index, rotation=60, ha="right", fontsize=8)
        ax.set_ylabel(f"{metric} (rad)")
        ax.set_title(f"{dataset}", fontsize=9)
    entries = {label: h for ax in axes[0] for h, label in zip(*ax.get_legend_handles_labels())}
    if entries:  # outside the last panel: no bar under it
        axes[0][-1].legend(list(entries.values()), list(entries), fontsize=8, loc="upper left",
                           bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_part_curves(curves: dict[str, dict[str, np.ndarray]], title: str = "") -> plt.Figure:
    """The paper's Figure 2: one panel per body part, one line per method."""
    methods = list(curves)
    parts = list(curves[methods[0]])
    cols = 3
    rows = int(np.ceil(len(parts) / cols))
    # constrained layout keeps the title clear of the panels' titles, and the legend (below
    # the panels: matplotlib's "outside upper" legend would share the title's row) off the curves
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.8 * rows + 0.6), squeeze=False,
                             layout="constrained")
    styles = line_styles(methods)
    for ax, part in zip(axes.flat, parts):
        for m in methods:
            c = curves[m][part]
            ax.plot((np.arange(len(c)) + 1) * 40, c, label=m, color=styles[m]["color"],
                    linestyle=styles[m]["linestyle"])
        ax.set_title(part.replace("_", " "), fontsize=9)
        ax.set_xlabel("ms")
        ax.set_ylabel("Euler error (rad)")
    for ax in list(axes.flat)[len(parts):]:
        ax.axis("off")
    _figure_legend(fig, axes.flat[0], fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig


def _figure_legend(fig: plt.Figure, ax, fontsize: float = 8, ncol: int | None = None) -> None:
    """One legend for all panels, below them (constrained layout keeps it clear of the
    panels and the figure title)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=ncol or min(len(labels), 4),
                   fontsize=fontsize, frameon=False)


SMOOTH_LOGS = 10  # the training curves' running mean, in logged batches
RUN_NAME = re.compile(r"^(?P<dataset>[^/\s]+)/(?P<action>.+?)\s+T=(?P<t_out>\d+)$")


def _run_group(name: str) -> tuple[str, str]:
    """'h36m/walking T=25' -> ('h36m, T=25 (long-term)', 'walking'); other names: one group."""
    m = RUN_NAME.match(name)
    if not m:
        return "", name
    horizon = {"25": "long-term", "10": "short-term"}.get(m["t_out"])
    return f"{m['dataset']}, T={m['t_out']}" + (f" ({horizon})" if horizon else ""), m["action"]


def _log_tick(value: float, _pos=None) -> str:
    """Plain numbers on a log axis, at 1, 2, 3 and 5 times a power of ten only."""
    if value <= 0:
        return ""
    mantissa = round(value / 10 ** np.floor(np.log10(value)), 6)
    return f"{value:g}" if mantissa in (1, 2, 3, 5) else ""


TRAINING_COLUMNS = 6  # panels per row of the training curves' small multiples


def plot_training_curves(logs: dict[str, pd.DataFrame], title: str = "") -> plt.Figure:
    """Training MSE of each run (``logs``: 'dataset/action T=t' -> its log) as small
    multiples: one panel per run, titled by its action, the panels of one dataset and
    horizon together (rows of at most TRAINING_COLUMNS, the group named on the first), all
    on one log scale so that panels compare at a glance."""
    groups: dict[str, dict[str, pd.DataFrame]] = {}
    for name, log in logs.items():
        group, label = _run_group(name)
        groups.setdefault(group, {})[label] = log
    groups = groups or {"": {}}
    rows = [(group, list(runs.items())[i:i + TRAINING_COLUMNS]) for group, runs in groups.items()
            for i in range(0, max(len(runs), 1), TRAINING_COLUMNS)]
    cols = min(TRAINING_COLUMNS, max(len(r) for _, r in rows) or 1)
    fig, axes = plt.subplots(len(rows), cols, figsize=(1.9 * cols + 0.6, 0.7 + 1.55 * len(rows)), squeeze=False,
                             sharex=True, sharey=True, layout="constrained")
    named = set()
    for axrow, (group, runs) in zip(axes, rows):
        for ax in axrow[len(runs):]:
            ax.axis("off")
        for ax, (label, log) in zip(axrow, runs):
            ax.plot(log["iteration"], log["mse"], lw=0.5, color="C0", alpha=0.25)
            smooth = log["mse"].rolling(SMOOTH_LOGS, min_periods=1, center=True).mean()
            ax.plot(log["iteration"], smooth, lw=1.1, color="C0")
            ax.set_title(label, fontsize=8)
            ax.tick_params(which="both", labelsize=6, labelleft=True, labelbottom=True)
        if group and group not in named:
            axrow[0].set_ylabel(f"{group}\ntraining MSE", fontsize=7)
            named.add(group)
    ax0 = axes[0, 0]
    ax0.set_yscale("log")
    ax0.yaxis.set_major_formatter(FuncFormatter(_log_tick))
    ax0.yaxis.set_minor_formatter(FuncFormatter(_log_tick))
    fig.supxlabel(f"iteration (line: running mean over {SMOOTH_LOGS} logged batches; faint: each logged batch; "
                  "MSE in normalized space)", fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig


class FigurePath(type(Path())):
    """A written figure's path that a notebook shows as the plain path
    (``results/figures/figure2.png``), not as ``PosixPath('...')``."""

    def __repr__(self) -> str:
        return self.as_posix()

    def _repr_pretty_(self, p, cycle) -> None:  # IPython's text/plain
        p.text(self.as_posix())


def save(fig: plt.Figure, out_dir: str | Path, name: str) -> Path:
    """Write ``figures/<name>.png``; returns its path relative to the repository where it
    lies inside it (what a notebook shows, so executed copies carry no machine's layout),
    as a Path that displays as the plain path."""
    folder = Path(out_dir) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.png"
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return FigurePath(display_path(path.resolve()))


def plot_prediction(observed: np.ndarray, target: np.ndarray, pred: np.ndarray, dataset: str,
                    every: int = 3, context: int = 6, title: str = "") -> plt.Figure:
    """Two rows of poses: ground truth and prediction, after the last ``context`` observed
    frames (grey). All arrays raw exp-map frames of one window."""
    skeleton = SKELETONS[dataset]
    rows = {"ground truth": target, "prediction": pred}
    obs = forward_kinematics(observed[-context::every], skeleton)
    futures = {name: forward_kinematics(f[every - 1::every], skeleton) for name, f in rows.items()}
    width = np.ptp(np.concatenate([obs, *futures.values()])[..., 0]) * 0.9 + 1e-9
    fig, axes = plt.subplots(2, 1, figsize=(12, 4.6), sharex=True)
    for ax, (name, fut) in zip(axes, futures.items()):
        for i, p in enumerate(obs):
            draw_pose(ax, p, skeleton, color="#999999", shift=i * width, lw=1.2)
        for i, p in enumerate(fut):
            draw_pose(ax, p, skeleton, color="#d62728" if name == "prediction" else "#333333",
                      shift=(len(obs) + i) * width, lw=1.5)
        ax.set_title(f"{name} (grey: observed; then every {every * 40} ms)", fontsize=9, loc="left")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


PAPER_COLOURS = {"RRNN": "C2", "CSS": "C3", "SkelNet": "C4"}


def _method_colour(method: str) -> str:
    """Our row of a method in the colour of the paper's (zero-velocity C1, others C0)."""
    if method.startswith("zero-velocity"):
        return "C1"
    return next((c for paper, c in PAPER_COLOURS.items() if method.startswith(paper)), "C0")


def _method_colours(methods) -> dict[str, str]:
    """method -> colour: a paper method's rows (ours and the paper's) in its PAPER_COLOURS
    colour, zero-velocity in C1, every other method in a colour of its own (PALETTE, none
    of the former), so two methods never share a colour by accident."""
    methods = list(dict.fromkeys(methods))
    fixed = {m: _method_colour(m) for m in methods}
    fixed = {m: c for m, c in fixed.items()
             if m.startswith("zero-velocity") or any(m.startswith(k) for k in PAPER_COLOURS)}
    taken = {to_hex(c) for c in [*fixed.values(), *PAPER_COLOURS.values(), "C1"]}
    free = iter([c for c in PALETTE if c not in taken] * (len(methods) + 1))
    return {m: fixed.get(m) or next(free) for m in methods}


def plot_noise(curves: pd.DataFrame, paper: dict | None = None, title: str = "") -> plt.Figure:
    """Table 4 as a figure: error against noise level, one panel per dataset, one line per
    method (ours solid, a method's paper row in its colour as dashed markers: ``paper``
    {dataset: {method: {level: value}}}); the value-as-variance reading dotted. One legend
    for both panels, below them (it covers no point)."""
    datasets = list(dict.fromkeys(curves["dataset"]))
    paper = paper or {}
    papers = [m for d in datasets for m in paper.get(d, {})]
    colours = _method_colours([*curves["method"], *papers])
    fig, axes = plt.subplots(1, len(datasets), figsize=(5 * len(datasets), 4.2), squeeze=False,
                             layout="constrained")
    entries: dict[str, object] = {}
    for ax, dataset in zip(axes[0], datasets):
        sel = curves[curves.dataset == dataset]
        for method, grp in sel.groupby("method", sort=False):
            baseline = method.startswith("zero-velocity")
            (line,) = ax.plot(grp.level, grp.value, "s" if baseline else "o", label=method,
                              color=colours[method], ls=":" if "variance" in method else "-",
                              alpha=0.6 if "variance" in method else 1.0)
            entries.setdefault(method, line)
        for method, values in paper.get(dataset, {}).items():  # one colour per method
            (line,) = ax.plot(list(values), list(values.values()), "x--", color=colours[method],
                              label=f"{method} (paper)")
            entries.setdefault(f"{method} (paper)", line)
        ax.set_title(dataset)
        ax.set_xlabel("noise level (Table 4 value)")
        ax.set_ylabel("long-term MoF (rad)")
    if entries:
        fig.legend(list(entries.values()), list(entries), loc="outside lower center",
                   ncol=min(len(entries), 3), fontsize=7, frameon=False)
    fig.suptitle(title, fontsize=10)
    return fig


def plot_part_grid(curves: dict[str, dict[str, dict[str, np.ndarray]]], title: str = "") -> plt.Figure:
    """Figure 2 for many actions: one row per action, one column per body part (and the
    complete pose), one line per method. ``curves``: action -> method -> part -> curve."""
    actions = list(curves)
    methods = list(curves[actions[0]])
    parts = list(curves[actions[0]][methods[0]])
    fig, axes = plt.subplots(len(actions), len(parts), figsize=(3.2 * len(parts), 2.4 * len(actions) + 0.8),
                             squeeze=False, sharex=True, layout="constrained")
    styles = line_styles(methods)
    for row, action in zip(axes, actions):
        for ax, part in zip(row, parts):
            for m in methods:
                c = curves[action][m][part]
                ax.plot((np.arange(len(c)) + 1) * 40, c, label=m, lw=1.4, color=styles[m]["color"],
                        linestyle=styles[m]["linestyle"])
            ax.tick_params(labelsize=8)
        row[0].set_ylabel(action, fontsize=10)
    for ax, part in zip(axes[0], parts):
        ax.set_title(part.replace("_", " "), fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("ms", fontsize=9)
    _figure_legend(fig, axes[0][0], fontsize=10)  # below the panels
    fig.suptitle(title, fontsize=10)
    return fig


def plot_part_gain(gains: dict[str, pd.DataFrame], title: str = "") -> plt.Figure:
    """Heatmaps of (without branches - SkelNet) per action and part; > 0: branches help.
    ``gains``: panel label -> DataFrame (actions x parts)."""
    fig, axes = plt.subplots(1, len(gains), figsize=(4.8 * len(gains), 0.35 * max(len(g) for g in gains.values()) + 1.8),
                             squeeze=False)
    vmax = max(float(np.nanmax(np.abs(g.values))) for g in gains.values()) or 1.0
    for ax, (label, g) in zip(axes[0], gains.items()):
        im = ax.imshow(g.values, cmap="RdBu", vmin=-vmax, vmax=vmax, aspect="auto")
        ax.set_xticks(range(g.shape[1]), [c.replace("_", " ") for c in g.columns], rotation=45,
                      ha="right", fontsize=7)
        ax.set_yticks(range(g.shape[0]), g.index, fontsize=7)
        for (i, j), v in np.ndenumerate(g.values):
            ax.text(j, i, f"{v:+.2f}", ha="center", va="center", fontsize=6)
        ax.set_title(label, fontsize=9)
    fig.subplots_adjust(wspace=0.45)
    fig.colorbar(im, ax=list(axes[0]), shrink=0.8, label="MoF without branches - SkelNet (rad)")
    fig.suptitle(title, fontsize=10)
    return fig


def plot_convergence(table: pd.DataFrame, title: str = "", metric: str | None = None) -> plt.Figure:
    """Each row's average long-term MoF at every iteration it was evaluated at (the study
    snapshots, and the budget check's for its rows), one panel per dataset. The y label
    names the table's ``metric`` column (or ``metric``) where there is one."""
    datasets = list(dict.fromkeys(table["dataset"]))
    fig, axes = plt.subplots(1, len(datasets), figsize=(5.5 * len(datasets), 3.8), squeeze=False)
    styles = row_styles(r for r in table["row"] if not r.startswith("zero-velocity"))
    for ax, dataset in zip(axes[0], datasets):
        sel = table[table.dataset == dataset]
        zv = sel[sel.row.str.startswith("zero-velocity")].average
        top = zv.max() + 0.1 if len(zv) else np.inf  # rows far above zero-velocity: off scale
        for row, grp in sel.groupby("row", sort=False):
            if row.startswith("zero-velocity"):  # no training: a level, not a curve
                ax.axhline(grp.average.iloc[0], color="gray", ls=":", lw=1, label=row)
            elif grp.average.max() > top:
                ax.plot([], [], label=f"{row} (off scale: {grp.average.min():.2f}+)", ms=3, lw=0,
                        color=styles[row]["color"], marker=styles[row]["marker"])
            else:
                ax.plot(grp.iteration, grp.average, label=row, lw=1, ms=4, **styles[row])
        ax.set_title(dataset)
    name = _metric_label(table, metric)
    ylabel = "average long-term MoF (rad)" if name == "MoF" else f"average {name} (rad)"
    return _iteration_panels(fig, axes[0], title, [ylabel] * len(datasets))


def _iteration_panels(fig: plt.Figure, axes, title: str, ylabels: list[str]) -> plt.Figure:
    """Label panels of an error against training iterations (``ylabels``: one per panel);
    one legend for every panel's lines, outside the last panel."""
    entries: dict[str, object] = {}
    for ax, ylabel in zip(axes, ylabels):
        ax.set_xlabel("training iteration")
        ax.set_ylabel(ylabel)
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    if entries:
        axes[-1].legend(list(entries.values()), list(entries), fontsize=6, bbox_to_anchor=(1.02, 1),
                        loc="upper left")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


SPLIT_NAMES = {"train": "training windows", "val": "validation windows (held out)"}


def plot_split_curves(curve: pd.DataFrame, reference: str, title: str = "",
                      metric: str | None = None) -> plt.Figure:
    """Average MoF over actions against iterations, one panel per split (train / val): how
    well each configuration fits the windows it trained on, and the held-out ones.
    ``reference`` (a label without iterations, e.g. zero-velocity) is drawn as a level.
    The y label names the metric: the table's ``metric`` column, else ``metric``, else "MoF"."""
    avg = curve[curve.action == "average"]
    splits = list(dict.fromkeys(avg["split"]))
    name = _metric_label(avg, metric)
    fig, axes = plt.subplots(1, len(splits), figsize=(5.5 * len(splits), 3.8), squeeze=False, sharey=True)
    styles = row_styles(label for label in avg["label"] if label != reference)
    for ax, split in zip(axes[0], splits):
        for label, grp in avg[avg.split == split].groupby("label", sort=False):
            if label == reference:
                ax.axhline(grp.value.iloc[0], color="gray", ls=":", lw=1, label=label)
            else:
                ax.plot(grp.iteration, grp.value, lw=1, ms=4, label=label, **styles[label])
        ax.set_title(SPLIT_NAMES.get(split, split))
        ax.tick_params(labelleft=True)  # every panel keeps its tick labels, shared scale or not
    ylabels = [f"{name} (rad), {'validation' if s == 'val' else 'training' if s == 'train' else s}"
               for s in splits]
    return _iteration_panels(fig, axes[0], title, ylabels)


def plot_loss_terms(terms: pd.DataFrame, alpha: float, beta: float, title: str = "") -> plt.Figure:
    """The C-RNN's two loss terms over training: the teacher-forced MSE (what the decoder
    learns from the ground truth) and the free-running one (what it is tested on)."""
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(terms["iteration"], terms["mse_forced"], lw=1, label=f"teacher-forced MSE (weight {alpha:g})")
    ax.plot(terms["iteration"], terms["mse_free"], lw=1, label=f"free-running MSE (weight {beta:g})")
    ax.set_xlabel("iteration")
    ax.set_ylabel("MSE (normalized)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_horizon(curves: pd.DataFrame, title: str = "") -> plt.Figure:
    """Error against the predicted frame's time, one line per method, one panel per dataset."""
    datasets = list(dict.fromkeys(curves["dataset"]))
    fig, axes = plt.subplots(1, len(datasets), figsize=(5 * len(datasets), 3.4), squeeze=False)
    styles = line_styles(curves["method"])
    for ax, dataset in zip(axes[0], datasets):
        for method, grp in curves[curves.dataset == dataset].groupby("method", sort=False):
            ax.plot(grp["ms"], grp["error"], ms=3, lw=1, label=method, **styles[method])
        ax.set_title(dataset)
        ax.set_xlabel("ms ahead (nominal 40 ms per frame)")
        ax.set_ylabel("Euler error (rad), mean over actions")
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_merge_weights(weights: pd.DataFrame, title: str = "") -> plt.Figure:
    """The Merging network's learned scalars per model: how much of SkelNet's (w_s) and of
    the C-RNN's (w_t) prediction enters the merge before the MLP corrects it."""
    labels = [f"{d}/{a} T={t}" for d, a, t in zip(weights.dataset, weights.action, weights.t_out)]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(max(5, 0.45 * len(labels) + 2), 3.4))
    ax.bar(x - 0.2, weights.w_s, 0.4, label="w_s (SkelNet)")
    ax.bar(x + 0.2, weights.w_t, 0.4, label="w_t (C-RNN)")
    ax.axhline(0.5, color="gray", ls=":", lw=1)
    ax.set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("learned weight (initial 0.5)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)  # off the bars
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_cells(cells: pd.DataFrame, title: str = "") -> plt.Figure:
    """Ours against the paper's number for every published cell, one point per cell,
    coloured by method (``group``; each group its own colour and marker), one panel per
    dataset; on the diagonal we reproduce the paper. A method not ahead of zero-velocity in
    its table (``behind_zero_velocity``) is drawn hollow, and the legend says so. One legend
    for both panels, below them."""
    datasets = list(dict.fromkeys(cells["dataset"])) or ["h36m"]
    styles = row_styles(cells["group"])
    fig, axes = plt.subplots(1, len(datasets), figsize=(4.6 * len(datasets), 5.0), squeeze=False,
                             layout="constrained")
    entries: dict[str, object] = {}
    for ax, dataset in zip(axes[0], datasets):
        sel = cells[cells.dataset == dataset]
        behind = sel["behind_zero_velocity"] if "behind_zero_velocity" in sel else pd.Series(False, sel.index)
        for group, grp in sel.groupby("group", sort=False):
            ahead, lagging = grp[~behind[grp.index]], grp[behind[grp.index]]
            style = dict(s=16, alpha=0.75, color=styles[group]["color"], marker=styles[group]["marker"])
            if len(ahead):
                entries.setdefault(group, ax.scatter(ahead.paper, ahead.value, label=group, **style))
            if len(lagging):
                hollow = ax.scatter(lagging.paper, lagging.value, facecolors="none",
                                    edgecolors=style.pop("color"), **style)
                entries.setdefault(group, hollow)
                entries.setdefault("hollow: not ahead of zero-velocity (not a reproduction)",
                                   ax.scatter([], [], s=16, facecolors="none", edgecolors="gray"))
        both = pd.concat([sel.paper, sel.value]).dropna() if len(sel) else pd.Series([0.0, 1.0])
        if both.empty:
            both = pd.Series([0.0, 1.0])
        lo, hi = float(both.min()) * 0.9, float(both.max()) * 1.05
        ax.plot([lo, hi], [lo, hi], color="gray", lw=1, ls="--")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        ax.set_title(dataset)
        ax.set_xlabel("paper")
        ax.set_ylabel("ours")
    if entries:
        fig.legend(list(entries.values()), list(entries), loc="outside lower center",
                   ncol=min(len(entries), 3), fontsize=7, frameon=False)
    fig.suptitle(title, fontsize=10)
    return fig
