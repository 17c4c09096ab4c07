"""Tables 3 and 4: the ablations and the noise study, and how much of a difference is noise.

Both studies are long-term (25 frames) in the headline regime (H3.6M one model per action,
CMU one pooled model), trained to the profile's study budget. Noise is applied by the
harness, in training (``training/loop.py``) and in evaluation (``evaluation.test_noise``), never
inside a model, so any predictor can be put through Table 4.

Eight test windows are few: ``compare.gap`` compares two methods window by
window on the same windows and bootstraps over windows, so a claim can be checked against
the 256-window protocol rather than read off the 8-window averages.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.data.parts import get_partition
from skelrepro.eval.compare import gap, side
from skelrepro.experiments.claims import Method, compare
from skelrepro.experiments.context import Context
from skelrepro.experiments.plan import (BUDGET_CHECK, LONG, NOISE_LEVELS, NOISE_READINGS, TABLE3,
                                        TABLE3_EXTRA, noise_std, reading_iterations, study_runs)
from skelrepro.experiments.rows import regime_note, study_seed_note
from skelrepro.models.skelnet import FAMILY as SKELNET
from skelrepro.reporting.paper import PAPER, T4_PARAMETERS
from skelrepro.reporting.tables import attach_paper, summary_rows, with_aggregates

METRIC = "MoF25"


def budget_note(ctx: Context, iteration: int) -> str:
    headline = ctx.profile.iterations
    extra = "" if iteration == headline else f"; the headline tables use {headline:,}"
    return (f"{iteration:,} iterations ({ctx.profile.name} profile{extra}), last model; "
            f"{study_seed_note(ctx.profile)}")


# ------------------------------------------------------------------ Table 3
ZV_REFERENCE = "zero-velocity (reference)"


def ablation_evaluations(ctx: Context, iteration: int, protocol: str,
                         labels: tuple[str, ...] | None = None) -> dict[str, dict]:
    """label -> {(dataset, action): Evaluation} for every Table 3 row, our extra rows and
    zero-velocity as a reference (what a model that has learnt nothing scores); or for
    ``labels`` only."""
    out = {}
    rows = {**TABLE3, **TABLE3_EXTRA}
    for label, variant in ((k, rows[k]) for k in (labels or rows)):
        evals = ctx.results.evaluations(study_runs(ctx.avail, ctx.profile.study_seeds, variant=variant),
                                        iteration, protocol)
        out[label] = {(run.dataset, action): ev for (run, action), ev in evals.items()}
    if labels is None:
        out[ZV_REFERENCE] = {(d, a): ctx.reference.zero_velocity(d, a, protocol, LONG, parts=protocol == "srnn8")
                             for d, acts in ctx.avail.items() for a in acts}
    return out


def ablation_table(ctx: Context, evaluations: dict[str, dict[str, dict]], iteration: int) -> pd.DataFrame:
    """Tidy Table 3: per variant, dataset and action the long-term MoF; averages beside the
    paper's (over all of its actions). ``evaluations``: protocol -> ablation_evaluations."""
    rows = []
    for protocol, by_label in evaluations.items():
        for label, evals in by_label.items():
            variant = {**TABLE3, **TABLE3_EXTRA}.get(label)
            for (dataset, action), ev in evals.items():
                note = (f"variant {variant}, {SKELNET.parameter_count(variant, dataset):,} parameters; "
                        f"{regime_note(dataset == 'cmu')}; {budget_note(ctx, iteration)}"
                        if variant else "repeats the last observed frame; no training")
                rows += summary_rows(dataset, protocol, label, action, {METRIC: ev.summary()[METRIC]},
                                     LONG, len(ev.windows), (METRIC,), note=note)
    return attach_paper(with_aggregates(rows), "table3", {k: k for k in TABLE3},
                        real_data=not ctx.synthetic)


def parameter_table(datasets: tuple[str, ...]) -> pd.DataFrame:
    """Parameters of every Table 3 row, per dataset (masked-out layer-1 entries excluded)."""
    return pd.DataFrame([{"row": label, "variant": variant,
                          **{d: SKELNET.parameter_count(variant, d) for d in datasets}}
                         for label, variant in {**TABLE3, **TABLE3_EXTRA}.items()]).set_index("row")


# paper claim -> (the row the paper says is better, the one it says is worse, the datasets
# its Table 3 makes the claim on: the long prior is worse on H3.6M, 1.19 vs 1.17, but
# better on CMU, 0.87 vs 0.89)
CLAIMS = {
    "the residual connection is essential": ("full", "w/o residual connection", ("h36m", "cmu")),
    "branches help": ("full", "w/o branches", ("h36m", "cmu")),
    "LReLUs help (no branches)": ("w/o branches", "w/o branches, w/o LReLUs", ("h36m", "cmu")),
    "dropout helps (no branches, no LReLUs)": ("w/o branches, w/o LReLUs",
                                               "w/o branches, w/o LReLUs, w/o dropout",
                                               ("h36m", "cmu")),
    "dropout and LReLUs help (no branches)": ("w/o branches", "w/o branches, w/o LReLUs, w/o dropout",
                                              ("h36m", "cmu")),
    "the full model beats the plain baseline": ("full", "w/o branches, w/o LReLUs, w/o dropout",
                                                ("h36m", "cmu")),
    "five parts beat UD": ("full", "SkelNet UD", ("h36m", "cmu")),
    "five parts beat LR": ("full", "SkelNet LR", ("h36m", "cmu")),
    "LReLU beats tanh": ("full", "w tanh", ("h36m", "cmu")),
    "the long prior does not help (H3.6M)": ("full", "w long prior", ("h36m",)),
    "the long prior helps (CMU)": ("w long prior", "full", ("cmu",)),
}
# the claims that are not "better beats worse" (compare.KINDS)
CLAIM_KINDS = {"the long prior does not help (H3.6M)": "no better"}


def claims_table(evaluations: dict[str, dict[str, dict]]) -> pd.DataFrame:
    """Each ablation claim of the paper, per dataset and protocol: the difference (worse -
    better, > 0 = as the paper claims) and its 95% window-bootstrap interval. The verdicts
    are the ledger's (claims_05), under the one rule (compare.verdict)."""
    rows = []
    for claim, (better, worse, datasets) in CLAIMS.items():
        for protocol, by_label in evaluations.items():
            for dataset in [d for d in dict.fromkeys(k[0] for k in by_label[better]) if d in datasets]:
                pick = lambda label: side({k: v for k, v in by_label[label].items() if k[0] == dataset})  # noqa: E731
                g = gap(pick(better), pick(worse))
                rows.append({"claim": claim, "dataset": dataset, "protocol": protocol,
                             "better": better, "worse": worse,
                             **{k: g[k] for k in ("difference", "ci_low", "ci_high", "actions", "windows")}})
    return pd.DataFrame(rows)


def claims_view(claims: pd.DataFrame) -> pd.DataFrame:
    """One row per claim and dataset: srnn8 and win256 side by side."""
    cell = claims.assign(cell=[f"{d:+.3f} [{lo:+.3f}, {hi:+.3f}]" for d, lo, hi in
                               zip(claims.difference, claims.ci_low, claims.ci_high)])
    return cell.pivot_table(index=["claim", "dataset"], columns="protocol", values="cell",
                            aggfunc="first", sort=False)


def ledger_rows(ctx: Context, evaluations: dict[str, dict[str, dict]], iteration: int) -> list[dict]:
    """Table 3's claims as ledger rows (each row against the one the paper puts it behind
    or ahead of). ``evaluations``: protocol -> ablation_evaluations()."""
    budget = budget_note(ctx, iteration)
    method = lambda label: Method(label, label if label in TABLE3 else None, budget,  # noqa: E731
                                  {p: side(by[label]) for p, by in evaluations.items() if label in by})
    zero = {p: side(by[ZV_REFERENCE]) for p, by in evaluations.items() if ZV_REFERENCE in by}
    rows = []
    for claim, (better, worse, datasets) in CLAIMS.items():
        for dataset in (d for d in datasets if ctx.avail.get(d)):
            rows.append(compare(claim, "Table 3", dataset, METRIC, method(better), method(worse),
                                zero, "05", kind=CLAIM_KINDS.get(claim, "beats"),
                                real_data=not ctx.synthetic))
    return rows


def part_means(ev, partition) -> dict[str, float]:
    """Each body part's mean error over windows and frames (and 'complete'): a record keeps
    the per-window part means on every protocol; a live evaluation computes them."""
    if hasattr(ev, "part_means"):
        return ev.part_means()
    return {p: float(c.mean()) for p, c in ev.part_curves(partition).items()}


def part_errors(evals: dict, dataset: str) -> pd.DataFrame:
    """Per action and body part, the long-term MoF restricted to that part's joints."""
    partition = get_partition(dataset, "five")
    rows = []
    for (ds, action), ev in evals.items():
        if ds == dataset:
            rows.append({"action": action, **part_means(ev, partition)})
    return pd.DataFrame(rows).set_index("action")


def convergence_table(ctx: Context, protocol: str, known: dict[int, dict] | None = None) -> pd.DataFrame:
    """Diagnostic, not a selection: each Table 3 row's average at every study snapshot, and
    the BUDGET_CHECK rows at the profile's ``budget_check`` iterations past the budget.
    ``known``: {iteration: ablation_evaluations} already computed (not evaluated again)."""
    known = known or {}
    plan = {it: None for it in sorted({*ctx.profile.study_snapshots, ctx.profile.study_iterations})}
    plan.update({it: BUDGET_CHECK for it in ctx.profile.budget_check})
    rows = []
    for it, labels in plan.items():
        evaluations = known[it] if it in known else ablation_evaluations(ctx, it, protocol, labels)
        for label, evals in evaluations.items():
            for dataset in dict.fromkeys(k[0] for k in evals):
                values = [ev.summary()[METRIC] for k, ev in evals.items() if k[0] == dataset]
                rows.append({"dataset": dataset, "row": label, "iteration": it, "metric": METRIC,
                             "protocol": protocol, "average": float(np.mean(values)),
                             "actions": len(values)})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ Table 4
def method_name(reading: str) -> str:
    return "SkelNet (ours)" if reading == "std" else "SkelNet (ours, value read as variance)"


def zv_name(reading: str) -> str:
    return "zero-velocity" if reading == "std" else "zero-velocity (value read as variance)"


def robustness_budgets(ctx: Context) -> dict[str, int]:
    """Iterations per noise reading (what Table 4's provenance records)."""
    return {reading: reading_iterations(ctx.profile, reading) for reading in NOISE_READINGS}


def robustness_evaluations(ctx: Context, protocol: str,
                           readings: tuple[str, ...] = tuple(NOISE_READINGS)) -> dict:
    """(reading, method, level) -> {(dataset, action): Evaluation}: SkelNet trained and
    tested at each noise level (level 0: the clean run), each reading at its own budget, and
    zero-velocity fed the same noisy seed frames."""
    out = {}
    for reading in readings:
        iteration = reading_iterations(ctx.profile, reading)
        for level in (0.0,) + NOISE_LEVELS:
            sigma = noise_std(level, reading)
            evals = ctx.results.evaluations(study_runs(ctx.avail, ctx.profile.study_seeds, noise_std=sigma),
                                            iteration, protocol)
            out[(reading, method_name(reading), level)] = {(r.dataset, a): ev for (r, a), ev in evals.items()}
            out[(reading, zv_name(reading), level)] = {
                (d, a): ctx.reference.zero_velocity(d, a, protocol, LONG, sigma)
                for d, acts in ctx.avail.items() for a in acts}
    return out


def robustness_table(ctx: Context, evaluations: dict) -> pd.DataFrame:
    """Tidy Table 4: metric ``noise <level>`` = long-term MoF with that noise in training and
    test; ``evaluations``: protocol -> robustness_evaluations."""
    rows = []
    for protocol, by_method in evaluations.items():
        for (reading, method, level), evals in by_method.items():
            sigma = noise_std(level, reading)
            for (dataset, action), ev in evals.items():
                if method == zv_name(reading):
                    note = f"noise std {sigma:.3f} on the observed frames; no training"
                else:
                    note = (f"noise std {sigma:.3f} on the inputs in training and test (targets clean); "
                            f"{regime_note(dataset == 'cmu')}; "
                            f"{budget_note(ctx, reading_iterations(ctx.profile, reading))}")
                rows += summary_rows(dataset, protocol, method, action, {f"noise {level}": ev.summary()[METRIC]},
                                     LONG, len(ev.windows), (f"noise {level}",), note=note)
    return attach_paper(with_aggregates(rows), "table4", {method_name("std"): "SkelNet"},
                        real_data=not ctx.synthetic)


def noise_curves(table: pd.DataFrame, protocol: str = "srnn8") -> pd.DataFrame:
    """Averages per dataset, method and noise level (the figure's data)."""
    sel = table[(table.action == "average") & (table.protocol == protocol)].copy()
    sel["level"] = sel.metric.str.replace("noise ", "").astype(float)
    return sel[["dataset", "method", "level", "value", "paper_published"]].reset_index(drop=True)


def paper_noise_rows(ctx: Context) -> dict | None:
    """The paper's Table 4 rows as {dataset: {method: {level: value}}} (for the figure);
    None on synthetic data, where the paper's numbers mean nothing."""
    if ctx.synthetic:
        return None
    out: dict = {}
    for (dataset, method, _, metric), v in PAPER["table4"].items():
        if dataset in ctx.avail:
            out.setdefault(dataset, {}).setdefault(method, {})[float(metric.split()[1])] = v
    return out


def noise_summary(table: pd.DataFrame) -> str:
    """Computed sentences: SkelNet vs zero-velocity at every level, and the growth with noise."""
    lines = []
    for (dataset, protocol), grp in table[table.action == "average"].groupby(["dataset", "protocol"], sort=False):
        for reading in NOISE_READINGS:
            by_level = lambda method: grp[grp.method == method].assign(  # noqa: E731
                level=lambda d: d.metric.str.removeprefix("noise ").astype(float)
            ).set_index("level")["value"].sort_index()
            ours, zv = by_level(method_name(reading)), by_level(zv_name(reading))
            if ours.empty:
                continue
            top = ours.index.max()
            ahead = [lv for lv in ours.index if ours[lv] < zv.get(lv, np.inf)]
            lines.append(
                f"- **{dataset}, {protocol}, value read as {reading}**: SkelNet "
                f"{ours[0.0]:.3f} clean → {ours[top]:.3f} at noise {top}"
                f" ({ours[top] - ours[0.0]:+.3f}); zero-velocity {zv[0.0]:.3f} → "
                f"{zv[top]:.3f}; SkelNet ahead of zero-velocity at "
                f"{len(ahead)}/{len(ours)} levels (SkelNet − zero-velocity: "
                + ", ".join(f"{ours[lv] - zv[lv]:+.3f}" for lv in ours.index) + ").")
    return "\n".join(lines)


def part_curve_grid(evals: dict[str, dict], dataset: str, labels: tuple[str, ...]) -> dict:
    """action -> label -> part -> per-frame error curve (Figure 2 for every action)."""
    partition = get_partition(dataset, "five")
    actions = [a for d, a in evals[labels[0]] if d == dataset]
    return {a: {label: evals[label][(dataset, a)].part_curves(partition) for label in labels}
            for a in actions}


def branch_gains(evaluations: dict[str, dict[str, dict]], dataset: str) -> dict[str, pd.DataFrame]:
    """Per protocol: (w/o branches - full) per action and part (> 0: the branches help)."""
    out = {}
    for protocol, by_label in evaluations.items():
        full = part_errors(by_label["full"], dataset)
        flat = part_errors(by_label["w/o branches"], dataset)
        n = len(next(iter(by_label["full"].values())).windows)
        out[f"{protocol} ({n} windows)"] = flat - full
    return out


def branch_summary(evaluations: dict[str, dict[str, dict]]) -> str:
    """Computed sentences: which parts the branches help, on the most windows available."""
    protocol = "win256" if "win256" in evaluations else next(iter(evaluations))
    lines = []
    for dataset in dict.fromkeys(k[0] for k in evaluations[protocol]["full"]):
        gain = branch_gains({protocol: evaluations[protocol]}, dataset)
        g = next(iter(gain.values()))
        mean = g.mean()
        wins = (g > 0).sum()
        body = [p for p in g.columns if p != "complete"]  # "complete": the whole pose
        parts = ", ".join(f"{p.replace('_', ' ')} {mean[p]:+.3f} ({wins[p]}/{len(g)} actions)"
                          for p in body)
        helped = [p.replace("_", " ") for p in body if mean[p] > 0 and wins[p] > len(g) / 2]
        lines.append(f"- **{dataset}, {protocol}**: mean gain of the branches per part: {parts}; "
                     f"whole pose {mean['complete']:+.3f} ({wins['complete']}/{len(g)} actions). "
                     f"Parts they help on average and in most actions: "
                     f"{', '.join(helped) if helped else 'none'}.")
    return "\n".join(lines)


def budget_summary(conv: pd.DataFrame) -> str:
    """Computed sentences: how much the rows still move after the study budget, whether the
    gap between the BUDGET_CHECK rows holds, and (with several all-row snapshots) whether
    the rows still change rank at the end."""
    lines = []
    better, worse = BUDGET_CHECK
    for dataset, grp in conv.groupby("dataset", sort=False):
        avg = grp.pivot_table(index="iteration", columns="row", values="average",
                              sort=False).sort_index()
        moved = [f"{row} {col.dropna().iloc[0]:.3f} → {col.dropna().iloc[-1]:.3f} "
                 f"({col.dropna().index[0]:,} → {col.dropna().index[-1]:,})"
                 for row, col in avg.items() if col.notna().sum() > 1]
        gap = (avg[worse] - avg[better]).dropna()
        text = f"- **{dataset}**: " + ("; ".join(moved) or "every row at one iteration only") + "."
        if ZV_REFERENCE in avg:
            text += f" Zero-velocity (no training): {avg[ZV_REFERENCE].dropna().iloc[0]:.3f}."
        avg = avg.drop(columns=ZV_REFERENCE, errors="ignore")
        if len(gap) > 1:
            text += (f" Gap {worse} − {better}: " +
                     ", ".join(f"{g:+.3f} at {it:,}" for it, g in gap.items()) + ".")
        complete = avg.dropna(axis=0, thresh=len(avg.columns))  # iterations with every row
        if len(complete) > 1:
            a, b = (list(complete.loc[it].sort_values().index) for it in complete.index[-2:])
            rank = [r for r in a if a.index(r) != b.index(r)]
            text += (f" From {complete.index[-2]:,} to {complete.index[-1]:,}, {len(rank)} of "
                     f"{len(a)} rows change rank{' (' + ', '.join(rank) + ')' if rank else ''}.")
        lines.append(text)
    return "\n".join(lines)


def parameter_note(datasets: tuple[str, ...]) -> str:
    """Table 4's parameter column: SkelNet's computed count beside the paper's."""
    counts = ", ".join(f"{d} {SKELNET.parameter_count('skelnet', d):,}" for d in datasets)
    return f"Parameters (Table 4's last column): SkelNet {counts} (paper: {T4_PARAMETERS['SkelNet']})."
