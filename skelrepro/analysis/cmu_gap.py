"""Notebook 07: where the CMU gap comes from, judged on a validation split.

Every configuration of ``plan.CMU_GAP`` / ``CMU_GAP_PER_ACTION`` trains without the first
training sequence of each action (``load(holdout=True)``) and is scored on windows of that
held-out sequence (``val``) and of the sequences it trained on (``train``), at every
snapshot. A choice (configuration and iteration) is made on ``val`` only; the test windows
give a labelled diagnostic, never a selection.

The actions are the evaluable CMU actions with training files of their own (washwindow has
none): the per-action configurations exist only for those, so every configuration is
compared on the same actions.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.eval.compare import gap, side
from skelrepro.eval.protocol import TRAINING, VALIDATION, split_windows
from skelrepro.experiments.context import Context
from skelrepro.experiments.evaldata import eval_data, nearest_table, zero_velocity_rows
from skelrepro.experiments.plan import (CMU_GAP, CMU_GAP_COMBINED, CMU_GAP_PER_ACTION,
                                        CMU_GAP_REFERENCE, COMBINED, COMBINED_CHANGES,
                                        COMBINED_PER_ACTION, COMBINED_PER_ACTION_STATS, LONG,
                                        cmu_gap_runs)
from skelrepro.models.nearest import grid_means
from skelrepro.reporting.export import column_cut_table
from skelrepro.reporting.names import NEAREST, ZERO_VELOCITY
from skelrepro.reporting.paper import lookup

METRIC = "MoF25"
ZV = ZERO_VELOCITY


def gap_actions(ctx: Context) -> tuple[str, ...]:
    return ctx.own


def gap_evaluations(ctx: Context, iteration: int, protocol: str) -> dict[str, dict[str, object]]:
    """label -> {action: Evaluation} for every configuration at ``iteration``."""
    actions = gap_actions(ctx)
    out: dict[str, dict] = {}
    for label, runs in cmu_gap_runs(ctx.avail, ctx.profile, actions).items():
        evals = ctx.results.evaluations(runs, iteration, protocol)
        out[label] = {action: ev for (_, action), ev in evals.items() if action in actions}
    return out


def zero_velocity_evaluations(ctx: Context, protocol: str) -> dict[str, object]:
    """{action: Evaluation} of zero-velocity on the same windows (it learns nothing)."""
    return {a: ctx.reference.zero_velocity("cmu", a, protocol, LONG, holdout=True) for a in gap_actions(ctx)}


def _rows(label: str, split: str, iteration: int | None, evals: dict) -> list[dict]:
    values = {a: ev.summary()[METRIC] for a, ev in evals.items()}
    values["average"] = float(np.mean(list(values.values())))
    return [{"label": label, "split": split, "iteration": iteration, "action": a, "value": v}
            for a, v in values.items()]


def split_table(ctx: Context) -> pd.DataFrame:
    """Per action: the held-out sequence, its frames and validation windows, and what is left
    to train on (every frame count at 25 fps); kept in the store's reference files."""
    def compute() -> pd.DataFrame:
        rows = []
        for action in gap_actions(ctx):
            data = eval_data("cmu", ctx.root, action, holdout=True)
            (seq, frames), = [(s, v) for s, v in data.val.items() if s[1] == action]
            rows.append({"action": action, "held out": "/".join(map(str, seq)), "frames": len(frames),
                         "val. windows": len(split_windows(data, action, LONG, VALIDATION)),
                         "training sequences left": len(data.train_ids(action)),
                         "training frames left": sum(len(data.train[k]) for k in data.train_ids(action))})
        return pd.DataFrame(rows)
    return ctx.reference.frame("cmu", "validation split", compute, actions=list(gap_actions(ctx)))


def _changes(fields: dict) -> str:
    parts = []
    for name, value in fields.items():
        if name == "changes":  # (field, value) pairs of the model's config
            parts += [f"{k} = {v}" for k, v in value]
        else:
            parts.append(f"{name} = {value}")
    return ", ".join(parts) or "none (the headline regime)"


def configuration_table() -> pd.DataFrame:
    """What each configuration changes against the headline regime."""
    rows = [{"configuration": label, "model": "one pooled model", "change": _changes(kw)}
            for label, kw in CMU_GAP.items()]
    rows += [{"configuration": label, "model": "one model per action",
              "change": f"{stats} normalization statistics"} for label, stats in CMU_GAP_PER_ACTION.items()]
    both = _changes(CMU_GAP_COMBINED)
    rows += [{"configuration": COMBINED, "model": "one pooled model", "change": both},
             {"configuration": COMBINED_PER_ACTION, "model": "one model per action",
              "change": f"{both}, pooled normalization statistics"}]
    return pd.DataFrame(rows)


def iterations(ctx: Context) -> tuple[int, ...]:
    return tuple(sorted({*ctx.profile.gap_snapshots, ctx.profile.gap_iterations}))


def curves(ctx: Context) -> pd.DataFrame:
    """Tidy: label, split (train / val), iteration, action, MoF25; the average over actions
    as action ``average``. Zero-velocity is one row per split (it does not train)."""
    rows = []
    for split in (TRAINING, VALIDATION):
        for it in iterations(ctx):
            for label, evals in gap_evaluations(ctx, it, split).items():
                rows += _rows(label, split, it, evals)
        rows += _rows(ZV, split, None, zero_velocity_evaluations(ctx, split))
    return pd.DataFrame(rows).assign(metric="MoF25")


def _validation_averages(curve: pd.DataFrame) -> pd.DataFrame:
    return curve[(curve.split == VALIDATION) & (curve.action == "average") & (curve.label != ZV)]


def best_iterations(curve: pd.DataFrame) -> dict[str, int]:
    """label -> the snapshot with its lowest validation average, in configuration order."""
    return {label: int(grp.loc[grp.value.idxmin(), "iteration"])
            for label, grp in _validation_averages(curve).groupby("label", sort=False)}


def choice(curve: pd.DataFrame) -> dict:
    """The configuration and snapshot with the lowest validation average (the only selection
    this notebook makes), beside the reference's best."""
    best = {label: float(grp.value.min())
            for label, grp in _validation_averages(curve).groupby("label", sort=False)}
    label, at = min(best, key=best.get), best_iterations(curve)
    return {"label": label, "iteration": at[label], "value": best[label],
            "reference_iteration": at[CMU_GAP_REFERENCE], "reference_value": best[CMU_GAP_REFERENCE]}


def choice_text(curve: pd.DataFrame) -> str:
    """The choice in one sentence (validation MoF25 averaged over the actions)."""
    c = choice(curve)
    return (f"Chosen on validation: {c['label']} at {c['iteration']:,} iterations, "
            f"{c['value']:.3f} (the headline regime's best: {c['reference_value']:.3f} at "
            f"{c['reference_iteration']:,}).")


def verdicts(ctx: Context) -> pd.DataFrame:
    """Each configuration against the reference at the fixed budget (no snapshot picked, so
    the windows that judge are not the ones that chose): the validation difference
    (reference - configuration, > 0 = the change helps), a 95% interval from resampling the
    validation windows, and whether validation supports keeping the change. The windows of
    one action overlap (one held-out file each), so the interval is, if anything, too narrow."""
    budget = ctx.profile.gap_iterations
    evals = {label: {("cmu", a): ev for a, ev in by_action.items()}
             for label, by_action in gap_evaluations(ctx, budget, VALIDATION).items()}
    rows = []
    for label, ev in evals.items():
        if label == CMU_GAP_REFERENCE:
            continue
        d = gap(side(ev), side(evals[CMU_GAP_REFERENCE]))
        verdict = ("helps" if d["ci_low"] > 0 else "hurts" if d["ci_high"] < 0
                   else "no difference the validation windows can show")
        rows.append({"configuration": label, "iteration": budget, "val. gain": d["difference"],
                     "ci low": d["ci_low"], "ci high": d["ci_high"], "verdict": verdict})
    return pd.DataFrame(rows)


def second_round_text(verdicts: pd.DataFrame) -> str:
    """Whether this run's first round still supports each change the second round combines
    (plan.COMBINED_CHANGES, fixed before these runs trained): each change's verdict, then
    what follows for the second round's rows."""
    by = verdicts.drop_duplicates("configuration").set_index("configuration")
    changes = (*COMBINED_CHANGES, COMBINED_PER_ACTION_STATS)
    unmeasured = [c for c in changes if c not in by.index]
    lost = [c for c in changes if c in by.index and by.loc[c, "verdict"] != "helps"]
    parts = [f"*{c}*: {by.loc[c, 'verdict']} ({by.loc[c, 'val. gain']:+.3f} "
             f"[{by.loc[c, 'ci low']:+.3f}, {by.loc[c, 'ci high']:+.3f}])" for c in changes if c in by.index]
    text = "The second round's changes on this run's first round: " + "; ".join(parts) + "."
    if unmeasured:
        text += f" Not measured here: {'; '.join(f'*{c}*' for c in unmeasured)}."
    if lost:
        return text + (f" {len(lost)} of the {len(changes)} no longer help"
                       f"{'s' if len(lost) == 1 else ''}, so read the second round's rows as a fixed "
                       "configuration, not as what this first round supports.")
    return text + (" Every measured one still helps." if not unmeasured else
                   " Every measured one still helps; the others cannot be checked here.")


def test_diagnostic(ctx: Context, curve: pd.DataFrame, protocols: tuple[str, ...]) -> pd.DataFrame:
    """Diagnostic only: each configuration's test MoF25 at its best *validation* iteration,
    per action and averaged, beside the paper's SkelNet; ``|ours - paper|`` on srnn8."""
    best_it = best_iterations(curve)
    rows = []
    for protocol in protocols:
        by_it = {it: gap_evaluations(ctx, it, protocol) for it in sorted(set(best_it.values()))}
        zv = zero_velocity_evaluations(ctx, protocol)
        for label in [*best_it, ZV]:
            evals = by_it[best_it[label]][label] if label != ZV else zv
            for action, ev in evals.items():
                paper = lookup("table1a", "cmu", "SkelNet", action, METRIC) if not ctx.synthetic else None
                rows.append({"protocol": protocol, "label": label, "action": action,
                             "iteration": best_it.get(label),
                             "value": ev.summary()[METRIC], "paper SkelNet": paper})
    df = pd.DataFrame(rows)
    df["|ours - paper|"] = (df["value"] - df["paper SkelNet"].astype(float)).abs()
    df["iteration"] = df["iteration"].astype("Int64")  # none for zero-velocity
    return df


def diagnostic_summary(diag: pd.DataFrame) -> pd.DataFrame:
    """Per protocol and configuration: average test MoF25 and mean |ours - paper|."""
    return diag.groupby(["protocol", "label"], sort=False).agg(
        average=("value", "mean"), mean_abs_to_paper=("|ours - paper|", "mean"),
        iteration=("iteration", "first")).reset_index()


def nearest_reference(ctx: Context) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The model-free nearest-neighbour baseline (models/nearest.py) on every evaluable CMU action,
    long-term, beside zero-velocity and the paper's SkelNet on the test windows (a baseline,
    not a selection: its k and match were chosen on validation), and its validation grid
    (MoF25 averaged over the actions with a held-out file; rows k, columns match)."""
    table, grid = nearest_table(ctx, {"cmu": ctx.avail["cmu"]}, ctx.profile.protocols, (LONG,))
    table = table[(table["metric"] == METRIC) & ~table["action"].isin(["average", "std"])]
    rows = []
    for _, r in table.iterrows():
        zv = zero_velocity_rows(ctx, "cmu", r["action"], r["protocol"], LONG, (METRIC,))[0]
        paper = (lookup("table1a", "cmu", "SkelNet", r["action"], METRIC)
                 if r["protocol"] == "srnn8" and not ctx.synthetic else np.nan)
        rows.append({"protocol": r["protocol"], "action": r["action"], NEAREST: r["value"],
                     ZV: zv["value"], "paper SkelNet": paper, "note": r["note"]})
    out = pd.DataFrame(rows)
    for protocol, grp in out.groupby("protocol", sort=False):
        mean = grp[[NEAREST, ZV, "paper SkelNet"]].astype(float).mean()
        avg = {"protocol": protocol, "action": "average", **mean.to_dict(),
               "note": f"over {len(grp)} actions"}
        out = pd.concat([out, pd.DataFrame([avg])], ignore_index=True)
    return out, grid_means(grid).unstack("match")


def nearest_against_skelnet(grid: pd.DataFrame, reference: pd.DataFrame, curve: pd.DataFrame) -> str:
    """One paragraph: the nearest neighbour against the SkelNet configurations, on validation
    (the same held-out windows) and on the test windows (srnn8, beside the paper)."""
    k, match = grid.stack().idxmin()
    val = _validation_averages(curve)
    best = val.loc[val.value.idxmin()]
    ref = val[val.label == CMU_GAP_REFERENCE].sort_values("iteration").iloc[-1]
    srnn8 = reference[reference.protocol == "srnn8"]
    test, n = srnn8[srnn8.action == "average"].iloc[0], int((srnn8.action != "average").sum())
    return (f"Validation MoF25, averaged over the held-out files: nearest neighbour (k = {k}, "
            f"match {match}) {grid.loc[k, match]:.3f} (optimistic: chosen among {grid.notna().sum().sum()} "
            f"grid points on these windows); SkelNet {CMU_GAP_REFERENCE} at {int(ref.iteration):,} "
            f"iterations {ref.value:.3f}; best SkelNet configuration and snapshot ({best.label}, "
            f"{int(best.iteration):,}) {best.value:.3f}.\n"
            f"Test (srnn8) average over {n} actions: nearest neighbour {test[NEAREST]:.3f}, "
            f"zero-velocity {test[ZV]:.3f}, the paper's SkelNet {test['paper SkelNet']:.3f}.")


def column_cut(ctx: Context) -> pd.DataFrame | None:
    """Diagnostic: the exported CMU predictions of Tables 1a/1b (notebook 2) scored on every
    column and on the official loader's first 96 only; None before notebook 2 has run."""
    paths = sorted(p for t in ("table1a", "table1b")
                   for p in (ctx.out_dir / "predictions" / t).glob("cmu_*.npz"))
    if not paths:
        return None
    cut = column_cut_table(paths)
    if ctx.synthetic:  # the paper's numbers are for the real files only
        cut["paper SkelNet"] = np.nan
    return cut
