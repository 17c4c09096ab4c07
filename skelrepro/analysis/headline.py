"""Notebook 02: SkelNet's headline tables (1a, 1b, 2), Figure 2 and the test-set-selection
diagnostic (the CMU column diagnostic reads the exported predictions: reporting/export.py).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.data.parts import get_partition
from skelrepro.eval.compare import side
from skelrepro.experiments.claims import Method, compare
from skelrepro.experiments.evaldata import zero_velocity_rows
from skelrepro.experiments.rows import regime_note
from skelrepro.models.skelnet import FAMILY as SKELNET
from skelrepro.reporting.names import METHOD, PER_ACTION, ZERO_VELOCITY, method_of
from skelrepro.reporting.tables import attach_paper, main_rows, summary_rows, with_aggregates
from skelrepro.training.runs import POOLED, RunConfig

PAPER_METHODS = {METHOD: "SkelNet", PER_ACTION: "SkelNet"}


def skelnet_table(ctx, table: str, iteration: int, protocols: tuple[str, ...],
                  metrics: tuple[str, ...], actions: tuple[str, ...] | None = None) -> tuple[pd.DataFrame, dict]:
    """SkelNet rows of ``table``'s runs, read from their records, beside zero-velocity and
    the paper.

    A method trained with several seeds gets one row per seed (``seed`` = 0, 1, ...) and
    the mean over them (``seed`` = "mean", the seeds' sample std in ``seed_sd``); a method
    of one seed, "seed N"; zero-velocity, "no training" (seed_label). The mean
    rows' average is the mean of the seeds' averages; their std is the std over actions of
    the seed means, its ``seed_sd`` the spread of the seeds' own stds. Returns the table and
    the srnn8 evaluations of the first seed (for predictions and plots). Actions listed in
    ``actions`` but not evaluable get a row saying so.
    """
    runs, avail = ctx.runs(table), ctx.avail
    rows, per_seed, first, seeds_of = [], {}, {}, {}
    for protocol in protocols:
        evals = ctx.results.evaluations(runs, iteration, protocol)
        if protocol == "srnn8":
            first = {k: v for k, v in evals.items() if k[0].seed == runs[0].seed}
        by_action: dict = {}
        for (run, action), ev in evals.items():
            if actions is None or action in actions:
                by_action.setdefault((run.dataset, action, method_of(run)), []).append((run, ev))
        done = set()
        for (dataset, action, method), items in by_action.items():
            seeds_of.setdefault((dataset, method), set()).update(run.seed for run, _ in items)
            rows += _skelnet_rows(dataset, protocol, action, method, items, metrics, iteration)
            if len(items) > 1:
                for run, ev in items:
                    note = f"{regime_note(run.action == POOLED)}; {iteration} iterations, last model; seed {run.seed}"
                    per_seed.setdefault(run.seed, []).extend(summary_rows(
                        dataset, protocol, method, action, ev.summary(), run.t_out, len(ev.windows),
                        metrics, note=note))
            if (dataset, action) in done:
                continue
            done.add((dataset, action))
            rows += zero_velocity_rows(ctx, dataset, action, protocol, runs[0].t_out, metrics)
    for action in actions or ():
        for dataset in sorted({r.dataset for r in runs}):
            if action not in avail.get(dataset, []):
                rows += [dict(dataset=dataset, protocol="srnn8", method=METHOD, action=action,
                              metric=m, value=np.nan, t_out=runs[0].t_out, n_windows=0,
                              note=f"{action}: not evaluable (test files missing from the data folder)")
                         for m in metrics]
    real = not ctx.synthetic
    mean = attach_paper(with_aggregates(rows), table, PAPER_METHODS, real_data=real)
    mean["seed"] = [seed_label(seeds_of.get((d, m), ())) for d, m in zip(mean["dataset"], mean["method"])]
    if not per_seed:
        return mean.assign(seed_sd=np.nan), first
    seeds = pd.concat([attach_paper(with_aggregates(r), table, PAPER_METHODS, real_data=real).assign(seed=str(s))
                       for s, r in sorted(per_seed.items())], ignore_index=True)
    key = ["dataset", "protocol", "method", "action", "metric"]
    spread = seeds.groupby(key, sort=False)["value"].std(ddof=1).rename("seed_sd").reset_index()
    mean = mean.merge(spread, on=key, how="left")
    return pd.concat([mean, seeds.assign(seed_sd=np.nan)], ignore_index=True), first


def seed_label(seeds) -> str:
    """What a row of a SkelNet table is, in its ``seed`` column: "mean" over several seeds,
    "seed N" where one seed trained it, "no training" for zero-velocity; a per-seed row of
    a multi-seed method says its seed alone ("0", "1", ...)."""
    seeds = sorted(seeds)
    if not seeds:
        return "no training"
    return "mean" if len(seeds) > 1 else f"seed {seeds[0]}"


def _skelnet_rows(dataset, protocol, action, method, items, metrics, iteration) -> list[dict]:
    """One action's rows: the mean over the seeds' evaluations, with how they were made."""
    summaries = pd.DataFrame([ev.summary() for _, ev in items])[list(metrics)]
    run, ev = items[0]
    seeds = sorted(r.seed for r, _ in items)
    regime = regime_note(run.action == POOLED)
    spread = f"mean of seeds {seeds} (± their sample std)" if len(seeds) > 1 else f"seed {seeds[0]}"
    note = f"{regime}; {iteration} iterations, last model (no test-set selection); {spread}"
    return summary_rows(dataset, protocol, method, action, summaries.mean().to_dict(), run.t_out,
                        len(ev.windows), metrics, note=note)


def part_curves(ctx, runs: dict[str, RunConfig], action: str, iteration: int) -> dict[str, dict[str, np.ndarray]]:
    """Figure 2: per-part error curves on srnn8, one entry per labelled run (from its
    record), and zero-velocity's (the level a model that has learnt nothing reaches)."""
    out = {}
    for label, run in runs.items():
        ev = ctx.results.evaluation(run, iteration, "srnn8", action)
        out[label] = ev.part_curves(get_partition(run.dataset, "five"))
    first = next(iter(runs.values()))
    zv = ctx.reference.zero_velocity(first.dataset, action, "srnn8", first.t_out, parts=True)
    out[ZERO_VELOCITY] = zv.part_curves(get_partition(first.dataset, "five"))
    return out


def closeness(tables: dict[str, pd.DataFrame | None], method: str = METHOD) -> pd.DataFrame:
    """Per table and dataset (srnn8): mean |ours - paper| over the actions with a published
    number, and how many actions that is; for a multi-seed table, the same mean per seed
    and its spread (sample std, min, max over the seeds)."""
    rows = []
    for name, df in tables.items():
        if df is None:
            continue
        sel = df[(df["protocol"] == "srnn8") & (df["method"] == method)
                 & ~df["action"].isin(["average", "std"]) & df["delta"].notna()]
        per_seed = sel[sel["seed"].astype(str).str.fullmatch(r"\d+")] if "seed" in sel else sel.iloc[:0]
        for dataset, g in main_rows(sel).groupby("dataset", sort=False):
            seeds = per_seed[per_seed["dataset"] == dataset].groupby("seed")["delta"].apply(
                lambda d: d.abs().mean())
            rows.append({"table": name, "dataset": dataset, "actions": g["action"].nunique(),
                         "mean |ours - paper|": round(float(g["delta"].abs().mean()), 3),
                         "seeds": len(seeds),
                         "seed sd": round(float(seeds.std()), 3) if len(seeds) > 1 else np.nan,
                         "seed min": round(float(seeds.min()), 3) if len(seeds) else np.nan,
                         "seed max": round(float(seeds.max()), 3) if len(seeds) else np.nan})
    return pd.DataFrame(rows, columns=["table", "dataset", "actions", "mean |ours - paper|",
                                       "seeds", "seed sd", "seed min", "seed max"])


def figure2_runs(ctx) -> dict[str, RunConfig]:
    """Figure 2's two long-term eating runs at the first seed, by label."""
    pair = {r.variant: r for r in ctx.runs("figure2") if r.seed == ctx.profile.seeds[0]}
    return {"SkelNet": pair["skelnet"], "w/o branches": pair["no_branches"]}


def first_windows(evaluations: dict) -> dict[str, tuple[str, object]]:
    """dataset -> (action, evaluation) of its first evaluated action: the window the
    animations show."""
    out: dict = {}
    for (run, action), ev in evaluations.items():
        out.setdefault(run.dataset, (action, ev))
    return out


def ledger_rows(ctx, iteration: int) -> list[dict]:
    """Figure 2's claim, the one this notebook measures on its own: on long-term eating the
    branches lower the error of the complete pose (SkelNet against w/o branches)."""
    if not ctx.has("h36m", "eating"):
        return []
    runs = figure2_runs(ctx)
    sides = {}
    for protocol in ctx.profile.protocols:
        for label, run in runs.items():
            ev = ctx.results.evaluation(run, iteration, protocol, "eating")
            sides.setdefault(label, {})[protocol] = side({("h36m", "eating"): ev})
        zv = ctx.reference.zero_velocity("h36m", "eating", protocol, runs["SkelNet"].t_out)
        sides.setdefault("zero", {})[protocol] = side({("h36m", "eating"): zv})
    budget = f"SkelNet {iteration:,}, seed {ctx.profile.seeds[0]}"
    better = Method(METHOD, None, budget, sides["SkelNet"])
    worse = Method("w/o branches (ours)", None, budget, sides["w/o branches"])
    return [compare("branches lower the error (long-term eating, Figure 2)", "Figure 2", "h36m",
                    "MoF25", better, worse, sides["zero"], "02", real_data=not ctx.synthetic)]


def training_logs(ctx, runs: list[RunConfig]) -> dict[str, pd.DataFrame]:
    """The training logs of the first seed's runs (the other seeds train the same way)."""
    first = min((r.seed for r in runs), default=0)
    return {f"{run.dataset}/{run.action} T={run.t_out}": ctx.results.log(run)
            for run in runs if run.seed == first}


def variant_table() -> pd.DataFrame:
    """Every named SkelNet configuration with its parameter count on both datasets."""
    rows = []
    for name, cfg in SKELNET.variants.items():
        counts = {d: SKELNET.parameter_count(name, d) for d in ("h36m", "cmu")}
        rows.append({"variant": name, "partition": cfg.partition, "branch_dims": cfg.branch_dims,
                     "activation": cfg.activation, "dropout": cfg.dropout, "final_act": cfg.final_act,
                     "residual": cfg.residual, "long_prior": cfg.long_prior,
                     "params_h36m": counts["h36m"], "params_cmu": counts["cmu"]})
    return pd.DataFrame(rows).set_index("variant")


SELECTED = "SkelNet (test-set selection)"


def test_selection_table(ctx, table: str, runs: list[RunConfig], snapshots: tuple[int, ...],
                         metric: str) -> pd.DataFrame:
    """The official code's practice, for comparison only: per action, the snapshot with the
    lowest srnn8 error. It selects on the test set, so it is never a headline number. The
    first seed's runs only (picking a seed on the test set too would flatter it further)."""
    runs = [r for r in runs if r.seed == runs[0].seed]
    rows = []
    best: dict = {}
    for it in snapshots:
        for (run, action), ev in ctx.results.evaluations(runs, it, "srnn8").items():
            value = ev.summary()[metric]
            if (run.dataset, action) not in best or value < best[(run.dataset, action)][0]:
                best[(run.dataset, action)] = (value, it, len(ev.windows))
    for (dataset, action), (value, it, n) in best.items():
        rows += summary_rows(dataset, "srnn8", SELECTED, action, {metric: value}, runs[0].t_out, n,
                             (metric,), note=f"seed {runs[0].seed}, best of snapshots {list(snapshots)} "
                                             f"on the TEST set: iteration {it} (optimistic, not a result)")
    return attach_paper(with_aggregates(rows), table, {SELECTED: "SkelNet"},
                        real_data=not ctx.synthetic)
