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

from .baselines import zero_velocity
from .context import Context
from .evaluation import evaluate
from .experiments import cmu_per_action_actions, eval_data, evaluate_runs
from .paper import lookup
from .plan import CMU_GAP, CMU_GAP_PER_ACTION, CMU_GAP_REFERENCE, LONG, cmu_gap_runs
from .protocol import TRAINING, VALIDATION, split_windows
from .runs import TrainConfig
from .studies import paired_difference

METRIC = "MoF25"
ZV = "zero-velocity"


def gap_actions(ctx: Context) -> tuple[str, ...]:
    return cmu_per_action_actions(ctx.root, ctx.avail)


def gap_evaluations(ctx: Context, iteration: int, protocol: str) -> dict[str, dict[str, object]]:
    """label -> {action: Evaluation} for every configuration at ``iteration``, plus
    zero-velocity on the same windows (data of the headline regime, validation held out)."""
    actions = gap_actions(ctx)
    avail = {"cmu": list(actions)}
    out: dict[str, dict] = {}
    for label, runs in cmu_gap_runs(ctx.avail, ctx.profile.seeds[0], actions).items():
        evals = evaluate_runs(runs, ctx.root, avail, iteration, protocol, ctx.device)
        out[label] = {action: ev for (_, action), ev in evals.items()}
    out[ZV] = {a: evaluate(eval_data("cmu", ctx.root, a, holdout=True), a, protocol, LONG, zero_velocity)
               for a in actions}
    return out


def split_table(ctx: Context) -> pd.DataFrame:
    """Per action: the held-out sequence, its frames and validation windows, and what is left
    to train on (every frame count at 25 fps)."""
    rows = []
    for action in gap_actions(ctx):
        data = eval_data("cmu", ctx.root, action, holdout=True)
        (seq, frames), = [(s, v) for s, v in data.val.items() if s[1] == action]
        rows.append({"action": action, "held out": "/".join(map(str, seq)), "frames": len(frames),
                     "val. windows": len(split_windows(data, action, LONG, VALIDATION)),
                     "training sequences left": len(data.train_ids(action)),
                     "training frames left": sum(len(data.train[k]) for k in data.train_ids(action))})
    return pd.DataFrame(rows)


def _changes(fields: dict) -> str:
    parts = []
    for name, value in fields.items():
        if isinstance(value, TrainConfig):  # only what differs from the official optimisation
            parts += [f"{k} = {v}" for k, v in value.changes().items()]
        else:
            parts.append(f"{name} = {value}")
    return ", ".join(parts) or "none (the headline regime)"


def configuration_table() -> pd.DataFrame:
    """What each configuration changes against the headline regime."""
    rows = [{"configuration": label, "model": "one pooled model", "change": _changes(kw)}
            for label, kw in CMU_GAP.items()]
    rows += [{"configuration": label, "model": "one model per action",
              "change": f"{stats} normalization statistics"} for label, stats in CMU_GAP_PER_ACTION.items()]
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
                if label == ZV and it != iterations(ctx)[0]:
                    continue
                values = {a: ev.summary()[METRIC] for a, ev in evals.items()}
                values["average"] = float(np.mean(list(values.values())))
                rows += [{"label": label, "split": split, "iteration": None if label == ZV else it,
                          "action": a, "value": v} for a, v in values.items()]
    return pd.DataFrame(rows)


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


def verdicts(ctx: Context, curve: pd.DataFrame) -> pd.DataFrame:
    """Each configuration against the reference, both at their best validation iteration:
    the validation difference (reference - configuration, > 0 = the change helps) with a
    95% interval over the validation windows, and whether validation supports keeping it."""
    best_it = best_iterations(curve)
    cache: dict[int, dict] = {}

    def at(label: str) -> dict:
        it = best_it[label]
        if it not in cache:
            cache[it] = gap_evaluations(ctx, it, VALIDATION)
        return {("cmu", a): ev for a, ev in cache[it][label].items()}

    reference = at(CMU_GAP_REFERENCE)
    rows = []
    for label in best_it:
        if label == CMU_GAP_REFERENCE:
            continue
        d = paired_difference(at(label), reference)
        verdict = ("helps" if d["ci_low"] > 0 else "hurts" if d["ci_high"] < 0
                   else "no difference the validation windows can show")
        rows.append({"configuration": label, "best iteration": best_it[label],
                     "reference best iteration": best_it[CMU_GAP_REFERENCE],
                     "val. gain": d["difference"], "ci low": d["ci_low"], "ci high": d["ci_high"],
                     "verdict": verdict})
    return pd.DataFrame(rows)


def test_diagnostic(ctx: Context, curve: pd.DataFrame, protocols: tuple[str, ...]) -> pd.DataFrame:
    """Diagnostic only: each configuration's test MoF25 at its best *validation* iteration,
    per action and averaged, beside the paper's SkelNet; ``|ours - paper|`` on srnn8."""
    best_it = best_iterations(curve)
    rows = []
    for protocol in protocols:
        by_it = {it: gap_evaluations(ctx, it, protocol) for it in sorted(set(best_it.values()))}
        for label in [*best_it, ZV]:
            evals = by_it[best_it[label]][label] if label != ZV else next(iter(by_it.values()))[ZV]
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
