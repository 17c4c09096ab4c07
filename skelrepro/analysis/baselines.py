"""Notebooks 08 and 09: the trained baselines the paper compares SkelNet with, RRNN
(Martinez et al. 2017) and CSS (Li et al. 2018), through SkelNet's harness: the same data
path, statistics, test windows and metric (their rows of Tables 1a, 1b and 2; of Table 4 in
notebook 09).

Each is trained as its own paper did (``plan.BASELINES``) and read at the profile's budget,
last model, no selection on the test windows. CSS is one 25-frame model per dataset: its
short-term rows are the first 10 frames of the same rollout. The budgets of the ``cpu``
profile are set from one validation curve per family (``curves``).
"""
from __future__ import annotations

from functools import partial

import numpy as np
import pandas as pd

from skelrepro.eval.compare import gap, side, summed
from skelrepro.eval.metrics import LONG_METRICS, TABLE2_METRICS, horizon_frame
from skelrepro.experiments.claims import Method, compare, printed_number
from skelrepro.experiments.context import Context
from skelrepro.experiments.evaldata import nearest_grid, nearest_table, skeltnet_evaluations, split_curve
from skelrepro.experiments.records import first_frames  # noqa: F401  (exercise 8.2 reads it here)
from skelrepro.experiments.plan import (BASELINES, CURVE_RUNS, LONG, NOISE_LEVELS, SHORT,
                                        TABLE2_ACTIONS, baseline_noise_runs, baseline_runs,
                                        noise_std, table_runs)
from skelrepro.experiments.rows import (LAST_MODEL, horizon_table, iterations_note, method_rows,
                                        skeltnet_budget_note, study_seed_note)
from skelrepro.experiments.rows import table2 as rows_table2
from skelrepro.models import css
from skelrepro.models.nearest import Choice, choose
from skelrepro.models.registry import get_family
from skelrepro.reporting import claims as ledger
from skelrepro.reporting.export import export_predictions
from skelrepro.reporting.names import BASELINES as BASELINE_NAMES
from skelrepro.reporting.names import METHOD, NEAREST, ZERO_VELOCITY
from skelrepro.reporting.paper import T4_PARAMETERS
from skelrepro.reporting.tables import attach_paper, summary_rows, with_aggregates

OURS = BASELINE_NAMES
ZV = ZERO_VELOCITY
PAPER_NAMES = {ours: paper for paper, ours in OURS.items()}
# each family's curve run (plan.CURVE_RUNS), its label, horizon and metric
CURVES = {"rrnn": ("RRNN (walking)", SHORT, "MoF10"), "css": ("CSS (every action)", LONG, "MoF25")}


def parameter_table() -> pd.DataFrame:
    """Parameters of each baseline as built here (the official graphs' counts), beside the
    paper's figure (its Table 4)."""
    rows = []
    for dataset in ("h36m", "cmu"):
        if dataset == "h36m":
            family, variant = BASELINES["RRNN"]
            rows.append(dict(method="RRNN", dataset=dataset, part="all (one action's model)",
                             parameters=get_family(family).parameter_count(variant, dataset)))
        family, variant = BASELINES["CSS"]
        model = get_family(family).model(variant, dataset, LONG)
        counts = css.part_counts(model)
        rows += [dict(method="CSS", dataset=dataset, part=part, parameters=counts[key])
                 for part, key in (("generator (used at test time)", "generator"),
                                   ("discriminator (training only)", "discriminator"))]
        rows.append(dict(method="CSS", dataset=dataset, part="generator + discriminator",
                         parameters=counts["generator"] + counts["discriminator"]))
    df = pd.DataFrame(rows)
    df["paper"] = df["method"].map(T4_PARAMETERS)
    return df


def budget_note(ctx: Context, method: str) -> str:
    regime = ("one model per action" if method == "RRNN" else
              "one model on every action, pooled stats, 25 frames (short-term: its first 10)")
    return (f"{regime}; {iterations_note(ctx.profile, BASELINES[method][0])}, "
            f"{ctx.profile.name} profile; {LAST_MODEL}; {study_seed_note(ctx.profile)}")


def protocols(ctx: Context) -> tuple[str, ...]:
    """The protocols the baselines are scored on (the smoke profile: srnn8 only)."""
    return ctx.profile.baseline_protocols or ctx.profile.protocols


def evaluations(ctx: Context, protocol: str) -> dict[tuple, object]:
    """(method, dataset, action, t_out) -> evaluation on ``protocol`` of every baseline run
    (from its record; CSS's short-term rows are its first 10 frames), zero-velocity
    included (ZV, from the data)."""
    out = {}
    for (method, dataset, action, t_out), run in baseline_runs(ctx.avail, ctx.profile).items():
        out[(method, dataset, action, t_out)] = ctx.results.evaluation(
            run, ctx.profile.budget(run.family), protocol, action, t_out)
        if (ZV, dataset, action, t_out) not in out:
            out[(ZV, dataset, action, t_out)] = ctx.reference.zero_velocity_for(run, action, protocol, t_out)
    return out


def _rows(ctx: Context, evals: dict, protocol: str, t_out: int, metrics: tuple[str, ...],
          actions: tuple[str, ...] | None = None) -> list[dict]:
    notes = {label: budget_note(ctx, label) for label in OURS}
    return method_rows(evals, protocol, (*OURS, ZV), t_out, metrics, OURS,  # the paper's row order
                       lambda label: notes.get(label, ""), actions)


def table1(ctx: Context, evals: dict[str, dict], t_out: int) -> pd.DataFrame:
    """The baselines' rows of Table 1(b) (T = 10) or 1(a) (T = 25), per action, beside
    zero-velocity and the paper. ``evals``: protocol -> evaluations()."""
    return horizon_table(evals, t_out, partial(_rows, ctx), PAPER_NAMES, ctx.synthetic)


def table2(ctx: Context, evals: dict[str, dict]) -> pd.DataFrame:
    """The baselines' rows of Table 2 (H3.6M, 80-400 ms, its three actions)."""
    return rows_table2(evals, partial(_rows, ctx), PAPER_NAMES, ctx.synthetic)


def nearest(ctx: Context) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The nearest-neighbour continuation (models/nearest.py, ours, no training) per action at
    both horizons, (k, match) chosen on validation per dataset and horizon; and the grid."""
    return nearest_table(ctx, ctx.avail, protocols(ctx), (SHORT, LONG))


def curves(ctx: Context) -> pd.DataFrame:
    """Each family's split curve: its curve run (plan.CURVE_RUNS) on its training windows
    and held-out files at every snapshot, zero-velocity as the level."""
    frames = []
    for family, (label, t_out, metric) in CURVES.items():
        frames.append(split_curve(ctx.results, CURVE_RUNS[family], label, t_out, metric))
    return pd.concat(frames, ignore_index=True)


def export(ctx: Context, evals: dict, t_out: int) -> list:
    """The baselines' predictions (srnn8) as results/predictions/table1{a,b}_{rrnn,css}/."""
    runs = baseline_runs(ctx.avail, ctx.profile)
    paths = []
    for method in OURS:
        pairs = {(runs[key], key[2]): ev for key, ev in evals.items()
                 if key[0] == method and key[3] == t_out}
        if pairs:
            table = f"table1{'b' if t_out == SHORT else 'a'}_{method.lower()}"
            paths += export_predictions(pairs, ctx.out_dir, table, method=OURS[method])
    return paths


def nearest_choices(ctx: Context, t_out: int = LONG) -> dict[str, Choice]:
    """dataset -> the nearest neighbour's (k, match) at ``t_out``, chosen on validation as
    its Table 1 rows choose it (the same grid, recomputed: it is deterministic)."""
    return {dataset: choose(nearest_grid(ctx, dataset, actions, t_out))
            for dataset, actions in ctx.avail.items() if actions}


def choice_table(choices: dict[str, Choice]) -> pd.DataFrame:
    """The nearest neighbour's choice per dataset, for reading."""
    return pd.DataFrame([{"dataset": d, "choice": c.label()} for d, c in choices.items()])


def noise_evaluations(ctx: Context, protocol: str, choices: dict[str, Choice]) -> dict[tuple, dict]:
    """(method, level) -> {(dataset, action): Evaluation} under Table 4's protocol (long-term,
    noise of std = level on the observed frames of every test window) for each baseline the
    profile trains with noise (plan.baseline_noise_runs: trained with the same noise), the
    nearest neighbour (``choices``: nearest_choices(), its library clean) and zero-velocity.
    Each model is loaded once (a CSS model serves all its actions)."""
    out: dict[tuple, dict] = {}
    for (method, dataset, action, level), run in baseline_noise_runs(ctx.avail, ctx.profile).items():
        out.setdefault((OURS[method], level), {})[(dataset, action)] = ctx.results.evaluation(
            run, ctx.profile.budget(run.family), protocol, action, LONG)
    for level in (0.0,) + NOISE_LEVELS:
        sigma = noise_std(level, "std")
        for dataset, actions in ctx.avail.items():
            for action in actions:
                out.setdefault((NEAREST, level), {})[(dataset, action)] = ctx.reference.nearest(
                    dataset, action, protocol, LONG, choices[dataset], sigma)
                out.setdefault((ZV, level), {})[(dataset, action)] = ctx.reference.zero_velocity(
                    dataset, action, protocol, LONG, sigma)
    return out


def _noise_note(ctx: Context, method: str, sigma: float, choice: Choice) -> str:
    if method in PAPER_NAMES:
        return (f"noise std {sigma:.3f} on the inputs in training and test (targets clean); "
                f"{budget_note(ctx, PAPER_NAMES[method])}")
    where = f"noise std {sigma:.3f} on the observed frames; no training"
    return where if method == ZV else f"{where}; {choice.label()} (Table 1(a)'s choice, on clean validation)"


def table4(ctx: Context, evals: dict[str, dict], choices: dict[str, Choice]) -> pd.DataFrame:
    """The baselines' rows of Table 4 (metric ``noise <level>``: long-term MoF with that noise),
    beside the paper's published averages. ``evals``: protocol -> noise_evaluations()."""
    metric = LONG_METRICS[-1]
    rows = []
    for protocol, by_method in evals.items():
        for (method, level), by_action in by_method.items():
            sigma = noise_std(level, "std")
            for (dataset, action), ev in by_action.items():
                rows += summary_rows(dataset, protocol, method, action,
                                     {f"noise {level}": ev.summary()[metric]}, LONG, len(ev.windows),
                                     (f"noise {level}",),
                                     note=_noise_note(ctx, method, sigma, choices[dataset]))
    return attach_paper(with_aggregates(rows), "table4", PAPER_NAMES, real_data=not ctx.synthetic)


# claim -> (better, worse, table, horizon, actions, datasets, kind): the paper's comparisons
# of its models with the trained baselines (Tables 1 and 2; Table 2 is Table 1(b)'s first
# frames on its three actions). The paper has RRNN on Human3.6M only, and calls SkelNet
# "comparable" with CSS short-term.
BOTH = ("h36m", "cmu")
CLAIMS = {
    "SkelNet beats RRNN (long-term)": ("SkelNet", "RRNN", "Table 1(a)", LONG, None, ("h36m",), "beats"),
    "SkelNet beats CSS (long-term)": ("SkelNet", "CSS", "Table 1(a)", LONG, None, BOTH, "beats"),
    "SkelNet beats RRNN (short-term)": ("SkelNet", "RRNN", "Table 1(b)", SHORT, None, ("h36m",), "beats"),
    "SkelNet is comparable with CSS (short-term)": ("SkelNet", "CSS", "Table 1(b)", SHORT, None, BOTH,
                                                    "comparable"),
    "Skel-TNet beats RRNN (short-term)": ("Skel-TNet", "RRNN", "Table 1(b)", SHORT, None, ("h36m",), "beats"),
    "Skel-TNet beats CSS (short-term)": ("Skel-TNet", "CSS", "Table 1(b)", SHORT, None, BOTH, "beats"),
    "SkelNet beats RRNN (Table 2 actions)": ("SkelNet", "RRNN", "Table 2", SHORT, TABLE2_ACTIONS, ("h36m",),
                                             "beats"),
    "SkelNet beats CSS (Table 2 actions)": ("SkelNet", "CSS", "Table 2", SHORT, TABLE2_ACTIONS, ("h36m",),
                                            "beats"),
}


def ours_evaluations(ctx: Context, protocols: tuple[str, ...]) -> dict[tuple, dict]:
    """(model, t_out, protocol) -> Side of SkelNet (every headline seed) and Skel-TNet."""
    out = {}
    for t_out, table in ((LONG, "table1a_test_selection"), (SHORT, "table1b")):
        runs = [r for r in table_runs(table, ctx.avail, ctx.profile) if r.variant == "skelnet"]
        for protocol in protocols:
            evals = ctx.results.evaluations(runs, ctx.profile.iterations, protocol)
            seeds = sorted({r.seed for r in runs})
            out[("SkelNet", t_out, protocol)] = side(*[{(r.dataset, a): e for (r, a), e in evals.items()
                                                        if r.seed == s} for s in seeds])
    for protocol in protocols:
        out[("Skel-TNet", SHORT, protocol)] = side(skeltnet_evaluations(ctx, protocol))
    return out


def ledger_rows(ctx: Context, evals: dict[str, dict], ours: dict[tuple, dict]) -> list[dict]:
    """Tables 1 and 2's comparisons as ledger rows. ``evals``: protocol -> evaluations();
    ``ours``: ours_evaluations()."""
    p = ctx.profile
    budgets = {"SkelNet": f"SkelNet {p.iterations:,}, seeds {list(p.seeds)}",
               "Skel-TNet": skeltnet_budget_note(ctx.profile), **{m: budget_note(ctx, m) for m in OURS}}

    def baseline(method, t_out):
        return {pr: side({(d, a): e for (m, d, a, t), e in ev.items() if m == method and t == t_out})
                for pr, ev in evals.items()}
    rows = []
    table2 = [horizon_frame(int(m[:-2])) for m in TABLE2_METRICS]
    for claim, (better, worse, table, t_out, actions, datasets, kind) in CLAIMS.items():
        metric, frames, paper_metric = f"MoF{t_out}", t_out, None
        if table == "Table 2":  # the mean over its five printed horizons, ours and the paper's
            metric, frames, paper_metric = "mean of 80-400 ms", table2, TABLE2_METRICS
        zero = baseline(ZV, t_out)
        b = Method(OURS.get(better, f"{better} (ours)"), better, budgets[better],
                   {pr: s for (m, t, pr), s in ours.items() if m == better and t == t_out})
        w = Method(OURS[worse], worse, budgets[worse], baseline(worse, t_out))
        for dataset in (d for d in datasets if ctx.avail.get(d)):
            have = any(k[0] == dataset for s in w.sides.values() for k in s)
            why = "" if have else f"{worse} is not trained at T = {t_out} on {dataset} in the {p.name} profile"
            rows.append(compare(claim, table, dataset, metric, b, w, zero, "08", frames=frames,
                                paper_metric=paper_metric, actions=actions, why=why, kind=kind,
                                real_data=not ctx.synthetic))
    return rows


# Table 4's comparisons: "SkelNet outperforms previous methods on the CMU motion capture
# dataset but keeps comparable in the Human3.6M dataset"; RRNN is on Human3.6M only, far behind
NOISE_CLAIMS = (("CSS", "h36m", "comparable"), ("CSS", "cmu", "beats"), ("RRNN", "h36m", "beats"))
T4_CMU_NOTE = ("which of the printed CMU pair is CSS's and which SkelNet's is our reading of a "
               "garbled extraction (docs/protocol.md#the-papers-tables)")


def noise_ledger_rows(ctx: Context, noisy: dict[str, dict], skelnet: dict[str, dict]) -> list[dict]:
    """Table 4's comparisons (SkelNet against CSS and RRNN at each noise level) as ledger
    rows. ``noisy``: protocol -> noise_evaluations(); ``skelnet``: protocol ->
    studies.robustness_evaluations(ctx, protocol, ("std",))."""
    p = ctx.profile
    rows = []
    for level in NOISE_LEVELS:
        ours = Method(METHOD, "SkelNet", f"SkelNet {p.study_iterations:,} (Table 4's budget)",
                      {pr: side(ev[("std", METHOD, level)]) for pr, ev in skelnet.items()})
        zero = {pr: side(ev[(ZV, level)]) for pr, ev in noisy.items() if (ZV, level) in ev}
        for method, dataset, kind in NOISE_CLAIMS:
            if not ctx.avail.get(dataset):
                continue
            other = Method(OURS[method], method, budget_note(ctx, method),
                           {pr: side(ev[(OURS[method], level)]) for pr, ev in noisy.items()
                            if (OURS[method], level) in ev})
            why = ("" if method in p.noise_baselines else
                   f"{method} is not trained under noise in the {p.name} profile")
            claim = f"SkelNet {'beats' if kind == 'beats' else 'is comparable with'} {method} under noise {level}"
            rows.append(compare(claim, "Table 4", dataset, f"noise {level}", ours, other, zero, "09",
                                why=why, kind=kind, paper_note=T4_CMU_NOTE if dataset == "cmu" else "",
                                real_data=not ctx.synthetic))
    return rows + noise_change_rows(ctx, noisy, skelnet)


# How SkelNet's gap to CSS moves from the lowest noise level to the highest, on the same
# windows. Of one table the paper says that the margins "are not increased as variance goes
# up" and that SkelNet is "slightly more robust": one difference of differences, (CSS -
# SkelNet) at the top level minus the same at the bottom one, judged as each claim reads it.
CHANGE_CLAIMS = {
    "SkelNet's error grows less with noise than CSS's": "beats",
    "the margin to CSS does not grow with noise": "no better",
}


def noise_change_rows(ctx: Context, noisy: dict[str, dict], skelnet: dict[str, dict]) -> list[dict]:
    """The two Table 4 claims on how the gap to CSS changes with noise, as ledger rows:
    compare.summed makes the change one paired gap between two sums of errors."""
    lo, hi = NOISE_LEVELS[0], NOISE_LEVELS[-1]
    css = OURS["CSS"]
    trained = "CSS" in ctx.profile.noise_baselines
    rows = []
    for dataset in (d for d in ("h36m", "cmu") if ctx.avail.get(d)):
        def pick(s, d=dataset):
            return {k: v for k, v in s.items() if k[0] == d}
        sk = {lv: {pr: pick(side(ev[("std", METHOD, lv)])) for pr, ev in skelnet.items()} for lv in (lo, hi)}
        cs = {lv: {pr: pick(side(ev[(css, lv)])) for pr, ev in noisy.items() if (css, lv) in ev}
              for lv in (lo, hi)}
        zv = {pr: pick(side(ev[(ZV, hi)])) for pr, ev in noisy.items() if (ZV, hi) in ev}
        paper = np.nan
        if not ctx.synthetic:
            printed = {(m, lv): printed_number("table4", dataset, m, "average", f"noise {lv}")
                       for m in ("SkelNet", "CSS") for lv in (lo, hi)}
            if all(v is not None for v in printed.values()):
                paper = ((printed[("CSS", hi)] - printed[("SkelNet", hi)])
                         - (printed[("CSS", lo)] - printed[("SkelNet", lo)]))
        why = "" if trained else f"CSS is not trained under noise in the {ctx.profile.name} profile"
        for claim, kind in CHANGE_CLAIMS.items():
            gaps, ahead = {}, (np.nan, np.nan)
            for pr in ("srnn8", "win256") if trained else ():
                if all(pr in s for s in (cs[lo], cs[hi], sk[lo], sk[hi])):
                    # the gap from the first sum to the second is the change of (CSS - SkelNet)
                    grows = (summed(sk[hi][pr], cs[lo][pr]), summed(cs[hi][pr], sk[lo][pr]))
                    better, worse = grows if kind == "beats" else grows[::-1]
                    gaps[pr] = gap(better, worse)
            if trained and "win256" in zv and "win256" in cs[hi]:
                ahead = (gap(sk[hi]["win256"], zv["win256"])["difference"],
                         gap(cs[hi]["win256"], zv["win256"])["difference"])
            rows.append(ledger.row(
                f"{claim} ({lo} to {hi})", "Table 4", dataset, f"noise {lo} to {hi}", METHOD, css,
                paper_difference=paper if kind == "beats" else -paper,
                paper_over="" if np.isnan(paper) else "printed averages, all actions",
                srnn8=gaps.get("srnn8"), win256=gaps.get("win256"),
                budgets=(f"SkelNet {ctx.profile.study_iterations:,} (Table 4's budget)", budget_note(ctx, "CSS")),
                ahead=ahead, notebook="09", why=why, kind=kind))
    return rows
