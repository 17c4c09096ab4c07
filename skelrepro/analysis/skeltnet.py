"""Notebook 04: Skel-TNet, its components and its ablations (Tables 5, 6 and the Skel-TNet
rows of Tables 1a, 1b, 2).

Every component of ``plan.SKELTNET`` is a run of its own, read at its family's budget (the
profile's), last model, no selection on the test windows. "w/o M" of Table 6 trains
nothing: it is the average of the spatial SkelNet's and the C-RNN's predictions. The
paper's "trained jointly (1)/(2)" rows are not specified well enough to build (which
parts are frozen when, for how long, with which losses), so Table 6 shows them as the
paper's numbers only, with that reason.
"""
from __future__ import annotations

from functools import partial

import numpy as np
import pandas as pd

from skelrepro.eval.compare import gap, side
from skelrepro.experiments.claims import Method, compare
from skelrepro.experiments.context import Context
from skelrepro.experiments.evaldata import run_actions, split_curve
from skelrepro.experiments.plan import CURVE_RUNS, SHORT, skeltnet_runs
from skelrepro.experiments.rows import (horizon_table, iterations_note, method_rows,
                                        skeltnet_budget_note)
from skelrepro.experiments.rows import table2 as rows_table2
from skelrepro.reporting.export import export_predictions
from skelrepro.reporting.names import METHOD, SKELTNET, SKELTNET_AVERAGE, ZERO_VELOCITY
from skelrepro.reporting.tables import attach_paper, with_aggregates
from skelrepro.experiments.records import UPSTREAM_MEAN
from skelrepro.training.runs import POOLED, RunConfig

AVERAGE = SKELTNET_AVERAGE
OURS = SKELTNET
ZV = ZERO_VELOCITY
# our method names -> the paper's, for the tables that print Skel-TNet beside SkelNet
BESIDE_SKELNET = {OURS["Skel-TNet"]: "Skel-TNet", METHOD: "SkelNet"}
BESIDE = ("Skel-TNet", "SkelNet", ZV)  # the rows of notebook 04's Tables 1 and 2
JOINTLY = ("trained jointly (1)", "trained jointly (2)")
JOINTLY_NOTE = ("not reproduced: the paper does not say which parts are frozen when, for how "
                "long or with which losses")


def budget(ctx: Context, run: RunConfig) -> int:
    return ctx.profile.budget(run.family)


def budget_note(ctx: Context) -> str:
    """How notebook 04's rows were trained, in one note."""
    return skeltnet_budget_note(ctx.profile)


def evaluations(ctx: Context, protocol: str) -> dict[tuple, object]:
    """(label, dataset, action, t_out) -> evaluation of every component on ``protocol``,
    the average "w/o M" and zero-velocity included, each once (a pooled CMU model is scored
    on every CMU action). The components' come from their records (the average from the
    Skel-TNet record, which keeps the mean of its two inputs); zero-velocity's from the
    store's reference files."""
    runs = skeltnet_runs(ctx.avail, ctx.profile)
    out = {}
    for (label, dataset, action, t_out), run in runs.items():
        for target in run_actions(run, ctx.avail):
            out[(label, dataset, target, t_out)] = ctx.results.evaluation(
                run, budget(ctx, run), protocol, target, t_out)
            if label == "spatial":
                merged = runs[("Skel-TNet", dataset, action, t_out)]
                out[(AVERAGE, dataset, target, t_out)] = ctx.results.evaluation(
                    merged, budget(ctx, merged), protocol, target, t_out, predictor=UPSTREAM_MEAN)
                out[(ZV, dataset, target, t_out)] = ctx.reference.zero_velocity_for(run, target, protocol, t_out)
    return out


def _rows(ctx: Context, labels: tuple[str, ...], evals: dict, protocol: str, t_out: int,
          metrics: tuple[str, ...], actions: tuple[str, ...] | None = None) -> list[dict]:
    """Table rows of ``labels`` (ZV for zero-velocity) at ``t_out``, on ``actions`` or all."""
    note = budget_note(ctx)
    return method_rows(evals, protocol, labels, t_out, metrics, OURS,
                       lambda label: "" if label == ZV else note, actions)


def table1(ctx: Context, evals: dict[str, dict], t_out: int) -> pd.DataFrame:
    """Table 1(b) (T = 10) or 1(a) (T = 25): Skel-TNet beside our SkelNet, zero-velocity and
    the paper, per action. ``evals``: protocol -> evaluations()."""
    return horizon_table(evals, t_out, partial(_rows, ctx, BESIDE),
                         BESIDE_SKELNET, ctx.synthetic)


def table2(ctx: Context, evals: dict[str, dict]) -> pd.DataFrame:
    """Table 2: H3.6M Euler error at 80-400 ms on its three actions (the evaluable ones)."""
    return rows_table2(evals, partial(_rows, ctx, BESIDE),
                       BESIDE_SKELNET, ctx.synthetic)


def table5(ctx: Context, evals: dict[str, dict]) -> pd.DataFrame:
    """Table 5: SkelNet, the C-RNN with the converging loss and with the sampling-based loss
    alone, each trained on its own, short-term, per action and averaged over every action."""
    labels = ("SkelNet", "C-RNN", "C-RNN (sampling-based loss)")
    rows = [r for protocol, ev in evals.items()
            for r in _rows(ctx, (*labels, ZV), ev, protocol, SHORT, ("MoF10",))]
    # the paper prints three actions per dataset and its average over all of them
    return attach_paper(with_aggregates(rows), "table5", {OURS[k]: k for k in labels},
                        real_data=not ctx.synthetic)


def table6(ctx: Context, evals: dict[str, dict]) -> pd.DataFrame:
    """Table 6: the average short-term MoF of Skel-TNet and its ablations over every
    action, the two jointly-trained rows as the paper's numbers only, and ours: Skel-TNet
    with the official code's flattening (it mixes the samples of a batch)."""
    labels = ("Skel-TNet", "w/o T", "w/o S", AVERAGE, "official flattening")
    rows = [r for protocol, ev in evals.items()
            for r in _rows(ctx, labels, ev, protocol, SHORT, ("MoF10",))]
    df = with_aggregates(rows)
    df = df[df["action"].isin(["average", "std"])]
    datasets = list(dict.fromkeys(df["dataset"]))
    extra = [dict(dataset=d, protocol="srnn8", method=label, action="average", metric="MoF10",
                  value=np.nan, t_out=SHORT, n_windows=0, note=JOINTLY_NOTE)
             for d in datasets for label in JOINTLY]
    df = pd.concat([df, pd.DataFrame(extra)], ignore_index=True)  # rows in the paper's order
    names = {**{OURS[k]: k for k in labels}, **{k: k for k in JOINTLY}}
    return attach_paper(df, "table6", names, real_data=not ctx.synthetic)


def horizon_curves(evals: dict, labels: tuple[str, ...], t_out: int = SHORT) -> pd.DataFrame:
    """Mean error per predicted frame over every action of each dataset, per component
    (``ZV``: zero-velocity, the level a component must get under)."""
    rows = []
    for (label, dataset, action, t), ev in evals.items():
        if label in labels and t == t_out:
            for frame, e in enumerate(ev.curve()):
                rows.append(dict(method=OURS.get(label, label), dataset=dataset, action=action,
                                 ms=(frame + 1) * 40, error=e))
    df = pd.DataFrame(rows)
    return df.groupby(["dataset", "method", "ms"], sort=False)["error"].mean().reset_index()


def merge_weights(ctx: Context) -> pd.DataFrame:
    """The learned (w_s, w_t) of every Skel-TNet Merging network."""
    rows = []
    for (label, dataset, action, t_out), run in skeltnet_runs(ctx.avail, ctx.profile).items():
        if label == "Skel-TNet":
            w_s, w_t = ctx.results.weights(run, budget(ctx, run)).tolist()
            rows.append(dict(dataset=dataset, action=action, t_out=t_out, w_s=w_s, w_t=w_t))
    return pd.DataFrame(rows)


def loss_terms(ctx: Context) -> pd.DataFrame:
    """The C-RNNs' two loss terms over training (unweighted MSE, normalized space), averaged
    over the H3.6M short-term runs, and the validation curve run's."""
    runs = [r for (label, d, a, t), r in skeltnet_runs(ctx.avail, ctx.profile).items()
            if label == "C-RNN" and d == "h36m" and t == SHORT]
    logs = [ctx.results.log(run).assign(action=run.action) for run in runs]
    if not logs:
        return pd.DataFrame(columns=["iteration", "mse_forced", "mse_free"])
    df = pd.concat(logs)
    return df.groupby("iteration")[["mse_forced", "mse_free"]].mean().reset_index()


def crnn_curve(ctx: Context) -> pd.DataFrame:
    """The C-RNN's split curve (evaldata.split_curve), MoF10: its reduced budget's check."""
    return split_curve(ctx.results, CURVE_RUNS["crnn"], "C-RNN (walking)", SHORT, "MoF10")


def claim(evals: dict[str, dict], dataset: str = "h36m", n_boot: int = 2000) -> pd.DataFrame:
    """The paper's central claim on 256 windows: Skel-TNet against each component alone
    (average MoF10 over the actions; gain > 0: Skel-TNet is better), with a 95% interval from
    resampling each action's windows (compare.gap)."""
    ev = evals["win256"]
    by_label = {}
    for (label, d, action, t), e in ev.items():
        if d == dataset and t == SHORT:
            by_label.setdefault(label, {})[(d, action)] = e
    rows = []
    for other in ("spatial", "C-RNN", AVERAGE, "SkelNet"):
        if other in by_label:
            diff = gap(side(by_label["Skel-TNet"]), side(by_label[other]), n_boot=n_boot)
            rows.append({"Skel-TNet against": OURS[other],
                         "gain": diff["difference"], "ci low": diff["ci_low"],
                         "ci high": diff["ci_high"]})
    return pd.DataFrame(rows)


def export(ctx: Context, evals: dict, t_out: int) -> list:
    """The Skel-TNet rows' predictions (srnn8) as results/predictions/table1{a,b}_skeltnet/."""
    runs = skeltnet_runs(ctx.avail, ctx.profile)
    pairs = {(runs[(label, d, a if d == "h36m" else POOLED, t)], a): ev
             for (label, d, a, t), ev in evals.items() if label == "Skel-TNet" and t == t_out}
    table = "table1b_skeltnet" if t_out == SHORT else "table1a_skeltnet"
    return export_predictions(pairs, ctx.out_dir, table, method=OURS["Skel-TNet"])


# claim -> (better, worse, paper table[, kind]): Table 1(b)'s against SkelNet, Table 5's
# components and losses, Table 6's ablations; each on both datasets
CLAIMS = {
    "Skel-TNet beats SkelNet (short-term)": ("Skel-TNet", "SkelNet", "Table 1(b)"),
    "SkelNet is comparable with the C-RNN": ("SkelNet", "C-RNN", "Table 5", "comparable"),
    "Skel-TNet beats the C-RNN": ("Skel-TNet", "C-RNN", "Table 5"),
    "the converging loss beats the sampling-based loss": ("C-RNN", "C-RNN (sampling-based loss)", "Table 5"),
    "Skel-TNet beats w/o T": ("Skel-TNet", "w/o T", "Table 6"),
    "Skel-TNet beats w/o S": ("Skel-TNet", "w/o S", "Table 6"),
    "Skel-TNet beats w/o M": ("Skel-TNet", AVERAGE, "Table 6"),
}


def _side_budget(ctx: Context, label: str) -> str:
    p = ctx.profile
    if label == "SkelNet":
        return f"SkelNet {p.budget('skelnet'):,}"
    if label.startswith("C-RNN"):
        return f"C-RNN {iterations_note(p, 'crnn')}"
    if label == AVERAGE:
        return "nothing trained: the spatial SkelNet and the C-RNN averaged"
    return budget_note(ctx)


def ledger_rows(ctx: Context, evals: dict[str, dict]) -> list[dict]:
    """This notebook's comparisons as ledger rows (short-term, MoF10)."""
    def sides(label):
        return {p: side({(d, a): e for (lab, d, a, t), e in ev.items() if lab == label and t == SHORT})
                for p, ev in evals.items()}
    paper = {AVERAGE: "w/o M"}
    zero = sides(ZV)
    rows = []
    for claim, (better, worse, table, *kind) in CLAIMS.items():
        for dataset in (d for d in ("h36m", "cmu") if ctx.avail.get(d)):
            b, w = (Method(OURS[k], paper.get(k, k), _side_budget(ctx, k), sides(k)) for k in (better, worse))
            rows.append(compare(claim, table, dataset, "MoF10", b, w, zero, "04", kind=(kind or ["beats"])[0],
                                real_data=not ctx.synthetic))
    return rows
