"""What evaluation reads, shared by every notebook: the evaluable actions, the data each
action is scored with (cached per process), a run's snapshot as a predictor, and the
zero-velocity rows every table shows.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from skelrepro.data.check import evaluable_actions
from skelrepro.data.dataset import load
from skelrepro.data.io import DataError
from skelrepro.data.manifest import data_id
from skelrepro.data.specs import CMU, H36M, get_spec
from skelrepro.eval.evaluation import evaluate
from skelrepro.eval.gait import frame_rate_table as frame_rate_table_of
from skelrepro.eval.metrics import LONG_METRICS, SHORT_METRICS
from skelrepro.eval.protocol import SOURCE_LEN, TRAINING, VALIDATION
from skelrepro.experiments.plan import LONG, SHORT, skeltnet_runs
from skelrepro.models.nearest import GRID_K, GRID_MATCH, choose, validation_grid
from skelrepro.reporting.names import NEAREST, ZERO_VELOCITY
from skelrepro.reporting.tables import attach_paper, summary_rows, with_aggregates
from skelrepro.training.runs import POOLED, RunConfig
from skelrepro.training.snapshots import load_snapshot, predictor


def available(root: str | Path) -> dict[str, list[str]]:
    """Evaluable actions per dataset found under ``root``. A dataset whose folder is absent
    is not listed; a corrupt file in one that is present raises DataError naming it."""
    out = {}
    for spec in (H36M, CMU):
        try:
            spec.locate(root)
        except DataError:
            continue
        out[spec.name] = evaluable_actions(spec, root)
    return out


def eval_data(dataset: str, root: str | Path, action: str, pooled: bool | None = None,
              holdout: bool = False):
    """The data an action is evaluated with. By default the regime of our SkelNet tables:
    H3.6M per-action statistics (the official code), CMU pooled statistics (Li et al.).
    ``holdout``: statistics without the validation sequences, which are loaded too.
    Cached per process."""
    if root is None:  # a context made without the data (ctx.root): it reads the store alone
        raise DataError(f"{dataset}/{action}: no data folder to read the raw files from (this context "
                        "reads the results store alone); run with --data, or read the synthetic "
                        "files with ctx.raw_root(...)")
    return _eval_data(dataset, str(root), action, dataset == "cmu" if pooled is None else pooled,
                      holdout)


@lru_cache(maxsize=64)
def _eval_data(dataset: str, root: str, action: str, pooled: bool, holdout: bool):
    spec = get_spec(dataset)
    if pooled:
        return load(spec, root, evaluable_actions(spec, root), stats="pooled", holdout=holdout)
    return load(spec, root, action, stats="per_action", holdout=holdout)


def run_eval_data(run: RunConfig, root: str | Path, action: str):
    """Test (and validation) data normalized with the statistics ``run`` was trained with."""
    return eval_data(run.dataset, root, action,
                     pooled=run.action == POOLED or run.stats == "pooled", holdout=run.holdout)


def zero_velocity_table(ctx, protocols: tuple[str, ...]) -> pd.DataFrame:
    """Zero-velocity on every evaluable action: 80-400 ms and MoF10 at T = 10, 560/1000 ms
    and MoF25 at T = 25 (the horizons the two test sets are defined for)."""
    rows = []
    for dataset, actions in ctx.avail.items():
        for action in actions:
            for protocol in protocols:
                for t_out, metrics in ((SHORT, SHORT_METRICS), (LONG, LONG_METRICS)):
                    rows += zero_velocity_rows(ctx, dataset, action, protocol, t_out, metrics)
    return attach_paper(with_aggregates(rows), "zero_velocity", {ZERO_VELOCITY: "zero-velocity"},
                        real_data=not ctx.synthetic)


def zero_velocity_rows(ctx, dataset: str, action: str, protocol: str, t_out: int,
                       metrics: tuple[str, ...]) -> list[dict]:
    """Zero-velocity's rows for one action, protocol and horizon (the floor every table
    shows), from the store's reference files (experiments/reference.py)."""
    ev = ctx.reference.zero_velocity(dataset, action, protocol, t_out)
    return summary_rows(dataset, protocol, ZERO_VELOCITY, action, ev.summary(), t_out,
                        len(ev.windows), metrics)


def frame_rate_table(ctx) -> pd.DataFrame:
    """The step periods of the walking sequences and the frame rate they imply (eval/gait.py),
    kept in the store's reference files."""
    return ctx.reference.frame("data", "frame rate", lambda: frame_rate_table_of(ctx.root, ctx.avail),
                               datasets=list(ctx.avail))


def run_predictor(run: RunConfig, data_id: str, iteration: int, device: str = "cpu"):
    """``run``'s snapshot at ``iteration`` as an evaluation.Predictor, whatever its family."""
    return predictor(load_snapshot(run, data_id, iteration, device), device)


def run_actions(run: RunConfig, avail: dict[str, list[str]]) -> list[str]:
    """Actions a run is evaluated on: its own, or every evaluable one for a pooled model."""
    return list(avail.get(run.dataset, [])) if run.action == POOLED else [run.action]


def split_curve(results, run: RunConfig, label: str, t_out: int, metric: str) -> pd.DataFrame:
    """A run trained with validation held out, scored on its training windows and on the
    held-out files at every snapshot its record holds (``metric`` averaged over the actions
    it is evaluated on), with zero-velocity as the level (a row without iterations): the
    curve a reduced budget is checked against (budget_table), in plots.plot_split_curves'
    layout. ``results``: the context's store of evaluations (experiments.results.Results)."""
    ctx, rows = results.ctx, []
    actions = run_actions(run, ctx.avail)
    for split in (TRAINING, VALIDATION):
        for it in results.iterations(run, split):
            value = np.mean([results.evaluation(run, it, split, a, t_out).summary()[metric] for a in actions])
            rows.append(dict(label=label, split=split, iteration=it, action="average", metric=metric,
                             value=value, family=run.family))
        value = np.mean([ctx.reference.zero_velocity_for(run, a, split, t_out).summary()[metric]
                         for a in actions])
        rows.append(dict(label=ZERO_VELOCITY, split=split, iteration=None, action="average", metric=metric,
                         value=value, family=run.family))
    return pd.DataFrame(rows)


def budget_reading(curve: pd.DataFrame, budget: int) -> dict:
    """What one model's split curve says of a reduced ``budget``, on its held-out windows:
    the error at the budget; ``left``, how much lower the curve still goes after it (what
    training on would gain); the whole curve's lowest and where (before the budget: stopping
    earlier would have done better); the last snapshot's error; zero-velocity's level."""
    held = curve[(curve.split == VALIDATION) & (curve.action == "average")]
    level = held.loc[held.iteration.isna(), "value"]
    model = held.dropna(subset=["iteration"])
    labels = set(model.label)
    if len(labels) != 1:
        raise ValueError(f"a budget is checked against one model's curve, not {sorted(labels) or 'none'}")
    label = labels.pop()
    errors = model.set_index(model.iteration.astype(int))["value"].sort_index()
    if not errors.index.is_unique:
        raise ValueError(f"{label}: its curve has two rows at one snapshot")
    if budget not in errors.index:
        raise ValueError(f"{label}: its curve has no snapshot at the budget {budget:,} "
                         f"(it has {', '.join(f'{i:,}' for i in errors.index)}): train its curve job first")
    at = float(errors[budget])
    metric = model["metric"].iloc[0] if "metric" in model else None
    return {"model": label, "metric": metric, "budget": budget, "at budget": at,
            "left": at - float(errors[errors.index >= budget].min()),
            "lowest": float(errors.min()), "lowest at": int(errors.idxmin()),
            "last at": int(errors.index[-1]), "at last": float(errors.iloc[-1]),
            "zero-velocity": float(level.iloc[0]) if len(level) else np.nan}


def budget_table(curves: pd.DataFrame, profile) -> pd.DataFrame:
    """Each family's split curve (split_curve) read at the profile's budget for it."""
    return pd.DataFrame([budget_reading(curve, profile.budget(family))
                         for family, curve in curves.groupby("family", sort=False)])


def evaluate_runs(runs: list[RunConfig], root: str | Path, avail: dict[str, list[str]],
                  iteration: int, protocol: str, device: str = "cpu") -> dict:
    """(run, action) -> Evaluation on ``protocol`` at each run's own horizon."""
    did = data_id(root)
    out = {}
    for run in runs:
        predict = run_predictor(run, did, iteration, device)
        for action in run_actions(run, avail):
            data = run_eval_data(run, root, action)
            out[(run, action)] = evaluate(data, action, protocol, run.t_out, predict, run.noise_std)
    return out


def nearest_grid(ctx, dataset: str, actions: list[str], t_out: int,
                 grid: tuple[tuple[int, ...], tuple[int, ...]] | None = None) -> pd.DataFrame:
    """The nearest neighbour's validation grid at ``t_out``: the horizon's last metric for
    every (k, match) of ``grid`` = (ks, matches) (None: the profile's, else GRID_K x
    GRID_MATCH) on the held-out training files of every action that has one long enough;
    kept in the store's reference files (made from the data once)."""
    ks, matches = grid or ctx.profile.nearest_grid or (GRID_K, GRID_MATCH)
    metric = (SHORT_METRICS if t_out == SHORT else LONG_METRICS)[-1]

    def compute() -> pd.DataFrame:
        held = {a: d for a in actions
                if (d := eval_data(dataset, ctx.root, a, holdout=True)).val
                and any(len(v) > SOURCE_LEN + t_out + d.spec.train_start_low
                        for k, v in d.val.items() if k[1] == a)}
        if not held:
            raise DataError(f"{get_spec(dataset).title}: no action has a validation file "
                            f"long enough for T = {t_out}")
        return validation_grid(held, t_out, metric, ks, matches)
    return ctx.reference.frame(dataset, "nearest-neighbour grid", compute, t_out=t_out, ks=list(ks),
                               matches=list(matches), actions=list(actions)).assign(dataset=dataset, t_out=t_out)



def nearest_table(ctx, avail: dict[str, list[str]], protocols: tuple[str, ...],
                  t_outs: tuple[int, ...] = (SHORT, LONG)) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The nearest-neighbour baseline (models/nearest.py) on ``avail``'s actions, its (k, match)
    chosen per dataset and horizon on the validation files (nearest_grid: the table's MoF
    averaged over the actions that have one). Returns the table and the grids behind it."""
    rows, grids = [], []
    for dataset, actions in avail.items():
        for t_out in t_outs:
            metrics = SHORT_METRICS if t_out == SHORT else LONG_METRICS
            scores = nearest_grid(ctx, dataset, actions, t_out)
            choice = choose(scores)
            grids.append(scores)
            n_choices = scores[["k", "match"]].drop_duplicates().shape[0]
            note = (f"{choice.label()}, chosen on validation ({metrics[-1]} averaged over the "
                    f"held-out training files of {scores['action'].nunique()} actions, "
                    f"{n_choices} choices); no training")
            for action in actions:
                own = action in ctx.trainable.get(dataset, ())
                for protocol in protocols:
                    ev = ctx.reference.nearest(dataset, action, protocol, t_out, choice)
                    rows += summary_rows(dataset, protocol, NEAREST, action, ev.summary(), t_out,
                                         len(ev.windows), metrics, note=note if own else
                                         note + "; no training file of its own: matched "
                                                "against every action's")
    table = attach_paper(with_aggregates(rows), "zero_velocity", {}, real_data=not ctx.synthetic)
    return table, pd.concat(grids, ignore_index=True)



def skeltnet_evaluations(ctx, protocol: str, t_out: int = SHORT) -> dict[tuple, object]:
    """(dataset, action) -> evaluation of Skel-TNet alone (for the baselines' comparisons)."""
    out = {}
    for (label, dataset, action, t), run in skeltnet_runs(ctx.avail, ctx.profile).items():
        if label == "Skel-TNet" and t == t_out:
            for target in run_actions(run, ctx.avail):
                out[(dataset, target)] = ctx.results.evaluation(run, ctx.profile.budget(run.family), protocol,
                                                              target, t_out)
    return out
