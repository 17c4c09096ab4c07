"""Which runs each table needs, and evaluating methods into tidy rows.

A table is a list of runs plus a layout of rows; notebooks ask for a table's runs, train
what is not cached, and evaluate. Nothing here knows how training is executed.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from . import engine, nearest
from .baselines import zero_velocity
from .data.check import evaluable_actions, trainable_actions
from .data.dataset import load
from .data.io import DataError
from .data.specs import CMU, H36M, get_spec
from .data.manifest import data_id
from .data.synthetic import is_synthetic
from .evaluation import evaluate
from .metrics import euler_errors, summarize
from .models.skelnet import VARIANTS, parameter_count
from .data.parts import get_partition
from .protocol import SOURCE_LEN, TRAINING, VALIDATION
from .plan import LONG, SHORT, TABLE2_ACTIONS  # noqa: F401  (notebook 02 reads ex.TABLE2_ACTIONS)
from . import paper as paper_numbers
from .runs import POOLED, RunConfig, run_dir, snapshot_path
from .tables import attach_paper, summary_rows, with_aggregates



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


SHORT_METRICS = ("80ms", "160ms", "240ms", "320ms", "400ms", "MoF10")
LONG_METRICS = ("560ms", "1000ms", "MoF25")


def eval_data(dataset: str, root: str | Path, action: str, pooled: bool | None = None,
              holdout: bool = False):
    """The data an action is evaluated with. By default the regime of our SkelNet tables:
    H3.6M per-action statistics (the official code), CMU pooled statistics (Li et al.).
    ``holdout``: statistics without the validation sequences, which are loaded too.
    Cached per process."""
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


def zero_velocity_table(root: str | Path, avail: dict[str, list[str]],
                        protocols: tuple[str, ...]) -> pd.DataFrame:
    """Zero-velocity on every evaluable action: 80-400 ms and MoF10 at T = 10, 560/1000 ms
    and MoF25 at T = 25 (the horizons the two test sets are defined for)."""
    rows = []
    for dataset, actions in avail.items():
        for action in actions:
            for protocol in protocols:
                for t_out, metrics in ((SHORT, SHORT_METRICS), (LONG, LONG_METRICS)):
                    rows += zero_velocity_rows(dataset, root, action, protocol, t_out, metrics)
    return attach_paper(with_aggregates(rows), "zero_velocity", {"zero-velocity": "zero-velocity"},
                        real_data=not is_synthetic(root))


def zero_velocity_rows(dataset: str, root: str | Path, action: str, protocol: str, t_out: int,
                       metrics: tuple[str, ...]) -> list[dict]:
    """Zero-velocity's rows for one action, protocol and horizon (the floor every table shows)."""
    ev = evaluate(eval_data(dataset, root, action), action, protocol, t_out, zero_velocity)
    return summary_rows(dataset, protocol, "zero-velocity", action, ev.summary(), t_out,
                        len(ev.windows), metrics)


NEAREST = "nearest neighbour (ours)"


def nearest_grid(root: str | Path, dataset: str, actions: list[str], t_out: int,
                 grid: tuple[tuple[int, ...], tuple[int, ...]] | None = None) -> pd.DataFrame:
    """The nearest neighbour's validation grid at ``t_out``: the horizon's last metric for
    every (k, match) of ``grid`` = (ks, matches) (None: nearest.GRID_K x GRID_MATCH) on the
    held-out training files of every action that has one long enough."""
    ks, matches = grid or (nearest.GRID_K, nearest.GRID_MATCH)
    metric = (SHORT_METRICS if t_out == SHORT else LONG_METRICS)[-1]
    held = {a: d for a in actions
            if (d := eval_data(dataset, root, a, holdout=True)).val
            and any(len(v) > SOURCE_LEN + t_out + d.spec.train_start_low
                    for k, v in d.val.items() if k[1] == a)}
    if not held:
        raise DataError(f"{get_spec(dataset).title}: no action has a validation file "
                        f"long enough for T = {t_out}")
    return nearest.validation_grid(held, t_out, metric, ks, matches).assign(dataset=dataset, t_out=t_out)


def nearest_table(root: str | Path, avail: dict[str, list[str]], protocols: tuple[str, ...],
                  t_outs: tuple[int, ...] = (SHORT, LONG),
                  grid: tuple[tuple[int, ...], tuple[int, ...]] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The nearest-neighbour baseline (nearest.py) on every evaluable action, its (k, match)
    chosen per dataset and horizon on the validation files (nearest_grid: the table's MoF
    averaged over the actions that have one). Returns the table and the grids behind it."""
    rows, grids = [], []
    for dataset, actions in avail.items():
        for t_out in t_outs:
            metrics = SHORT_METRICS if t_out == SHORT else LONG_METRICS
            scores = nearest_grid(root, dataset, actions, t_out, grid)
            choice = nearest.choose(scores)
            grids.append(scores)
            n_choices = scores[["k", "match"]].drop_duplicates().shape[0]
            note = (f"{choice.label()}, chosen on validation ({metrics[-1]} averaged over the "
                    f"held-out training files of {scores['action'].nunique()} actions, "
                    f"{n_choices} choices); no training")
            for action in actions:
                data = eval_data(dataset, root, action)
                predict = nearest.nearest_neighbour(data, action, choice)
                own = data.train_ids(action) == nearest.library_ids(data, action)
                for protocol in protocols:
                    ev = evaluate(data, action, protocol, t_out, predict)
                    rows += summary_rows(dataset, protocol, NEAREST, action, ev.summary(), t_out,
                                         len(ev.windows), metrics, note=note if own else
                                         note + "; no training file of its own: matched "
                                                "against every action's")
    table = attach_paper(with_aggregates(rows), "zero_velocity", {}, real_data=not is_synthetic(root))
    return table, pd.concat(grids, ignore_index=True)


# ---------------------------------------------------------------- SkelNet tables
METHOD = "SkelNet (ours)"
PER_ACTION = "SkelNet per-action (ours)"  # CMU models trained on one action each
PAPER_METHODS = {METHOD: "SkelNet", PER_ACTION: "SkelNet"}


def method_of(run: RunConfig) -> str:
    """Headline regime -> METHOD; CMU per-action models get their own, labelled rows."""
    return PER_ACTION if run.dataset == "cmu" and run.action != POOLED else METHOD


def cmu_per_action_actions(root: str | Path, avail: dict[str, list[str]]) -> tuple[str, ...]:
    """Evaluable CMU actions that have training files of their own."""
    if "cmu" not in avail:
        return ()
    own = set(trainable_actions(CMU, root))
    return tuple(a for a in avail["cmu"] if a in own)


TABLE2_METRICS = ("80ms", "160ms", "240ms", "320ms", "400ms")


def run_predictor(run: RunConfig, data_id: str, iteration: int, device: str = "cpu"):
    """``run``'s snapshot at ``iteration`` as an evaluation.Predictor, whatever its family."""
    return engine.predictor(engine.load_snapshot(run, data_id, iteration, device), device)


def run_actions(run: RunConfig, avail: dict[str, list[str]]) -> list[str]:
    """Actions a run is evaluated on: its own, or every evaluable one for a pooled model."""
    return list(avail.get(run.dataset, [])) if run.action == POOLED else [run.action]


def split_curve(run: RunConfig, root: str | Path, avail: dict[str, list[str]],
                iterations: list[int], label: str, t_out: int, metric: str,
                device: str = "cpu") -> pd.DataFrame:
    """A run trained with validation held out, scored on its training windows and on the
    held-out files at every snapshot it has among ``iterations`` (``metric`` averaged over
    the actions it is evaluated on), with zero-velocity as the level (a row without
    iterations): the curve a reduced budget is read off, in plots.plot_split_curves' layout."""
    did, rows = data_id(root), []
    actions = run_actions(run, avail)
    data = {a: run_eval_data(run, root, a) for a in actions}
    for split in (TRAINING, VALIDATION):
        for it in sorted(set(iterations)):
            if snapshot_path(run, did, it).exists():
                predict = run_predictor(run, did, it, device)
                value = np.mean([evaluate(data[a], a, split, t_out, predict).summary()[metric] for a in actions])
                rows.append(dict(label=label, split=split, iteration=it, action="average", value=value))
        value = np.mean([evaluate(data[a], a, split, t_out, zero_velocity).summary()[metric] for a in actions])
        rows.append(dict(label="zero-velocity", split=split, iteration=None, action="average", value=value))
    return pd.DataFrame(rows)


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


def skelnet_table(table: str, runs: list[RunConfig], root: str | Path,
                  avail: dict[str, list[str]], iteration: int, protocols: tuple[str, ...],
                  metrics: tuple[str, ...], actions: tuple[str, ...] | None = None,
                  device: str = "cpu") -> tuple[pd.DataFrame, dict]:
    """SkelNet rows (mean over seeds) beside zero-velocity and the paper.

    Returns the table and the srnn8 evaluations of the first seed (for predictions/plots).
    Actions listed in ``actions`` but not evaluable get a row saying so.
    """
    rows, first = [], {}
    for protocol in protocols:
        evals = evaluate_runs(runs, root, avail, iteration, protocol, device)
        if protocol == "srnn8":
            first = {k: v for k, v in evals.items() if k[0].seed == runs[0].seed}
        by_action: dict = {}
        for (run, action), ev in evals.items():
            if actions is None or action in actions:
                by_action.setdefault((run.dataset, action, method_of(run)), []).append((run, ev))
        done = set()
        for (dataset, action, method), items in by_action.items():
            rows += _skelnet_rows(dataset, protocol, action, method, items, metrics, iteration)
            if (dataset, action) in done:
                continue
            done.add((dataset, action))
            rows += zero_velocity_rows(dataset, root, action, protocol, runs[0].t_out, metrics)
    for action in actions or ():
        for dataset in sorted({r.dataset for r in runs}):
            if action not in avail.get(dataset, []):
                rows += [dict(dataset=dataset, protocol="srnn8", method=METHOD, action=action,
                              metric=m, value=np.nan, t_out=runs[0].t_out, n_windows=0,
                              note=f"{action}: not evaluable (test files missing from the data folder)")
                         for m in metrics]
    return attach_paper(with_aggregates(rows), table, PAPER_METHODS, real_data=not is_synthetic(root)), first


def regime_note(pooled: bool) -> str:
    """How a SkelNet row was trained: one pooled model, or one model per action."""
    return ("one model on all actions, pooled stats" if pooled
            else "one model per action, per-action stats")


def _skelnet_rows(dataset, protocol, action, method, items, metrics, iteration) -> list[dict]:
    """One action's rows: the mean over the seeds' evaluations, with how they were made."""
    summaries = pd.DataFrame([ev.summary() for _, ev in items])[list(metrics)]
    run, ev = items[0]
    seeds = sorted(r.seed for r, _ in items)
    regime = regime_note(run.action == POOLED)
    spread = (f"mean of seeds {seeds}, seed sd " + ", ".join(f"{m} {v:.3f}" for m, v in
                                                           summaries.std(ddof=1).items())
              if len(seeds) > 1 else f"seed {seeds[0]}")
    note = f"{regime}; {iteration} iterations, last model (no test-set selection); {spread}"
    return summary_rows(dataset, protocol, method, action, summaries.mean().to_dict(), run.t_out,
                        len(ev.windows), metrics, note=note)


def export_predictions(evals: dict, out_dir: str | Path, table: str,
                       method: str | None = None) -> list[Path]:
    """results/predictions/<table>/<dataset>_<action>.npz: raw exp-map predictions (float32)
    with the ground truth, the observed frames and the window starts, for re-scoring.
    ``evals``: {(run, action): Evaluation}; ``method`` names them all (default: method_of)."""
    folder = Path(out_dir) / "predictions" / table
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for (run, action), ev in evals.items():
        tag = "" if (method or method_of(run) == METHOD) else "_per_action"
        method_name = method or method_of(run)
        path = folder / f"{run.dataset}_{action}{tag}.npz"
        np.savez_compressed(
            path, prediction=ev.pred.astype(np.float32), ground_truth=ev.target.astype(np.float32),
            observed=ev.observed.astype(np.float32), starts=ev.windows.starts,
            sequences=np.array(["/".join(map(str, s)) for s in ev.windows.seqs]),
            dataset=run.dataset, action=action, protocol=ev.windows.protocol, method=method_name)
        paths.append(path)
    return paths


def rescore(path: str | Path, columns: int | None = None, hold_still: bool = False) -> dict[str, float]:
    """Score an exported predictions file with the library's metric (float64).

    ``columns``: count only the first that many columns (a diagnostic). ``hold_still``:
    score the last observed frame held still instead of the file's prediction.
    """
    z = np.load(path)
    spec = get_spec(str(z["dataset"]))
    target, observed = z["ground_truth"].astype(np.float64), z["observed"].astype(np.float64)
    pred = (np.repeat(observed[:, -1:], target.shape[1], axis=1) if hold_still
            else z["prediction"].astype(np.float64))
    dims = None if columns is None else np.arange(columns)
    return summarize(euler_errors(pred, target, spec.euler, observed=observed, dims=dims))


# The official SkelNet loader reads only the first 96 of the 117 CMU columns (32 of 39
# triplets), so a metric over its data would skip the last seven triplets.
OFFICIAL_CMU_COLUMNS = 96


def column_cut_table(paths: list[Path], columns: int = OFFICIAL_CMU_COLUMNS) -> pd.DataFrame:
    """Diagnostic, not a result: exported CMU predictions (and zero-velocity on the same
    windows) scored on every column and on the first ``columns`` only, beside the paper's
    SkelNet. It measures how much of the CMU gap a different dim set could explain."""
    rows = []
    for path in paths:
        z = np.load(path)
        if str(z["dataset"]) != "cmu" or str(z["method"]) != METHOD:
            continue
        action, metric = str(z["action"]), f"MoF{z['ground_truth'].shape[1]}"
        for method, zv in ((METHOD, False), ("zero-velocity", True)):
            every, cut = (rescore(path, c, zv)[metric] for c in (None, columns))
            rows.append({"action": action, "method": method, "metric": metric,
                         "every column": every, f"first {columns}": cut, "change": cut - every,
                         "paper SkelNet": paper_numbers.lookup(
                             "table1a" if metric == "MoF25" else "table1b", "cmu", "SkelNet", action, metric)})
    return pd.DataFrame(rows)


def part_curves(runs: dict[str, RunConfig], root: str | Path, action: str, iteration: int,
                device: str = "cpu") -> dict[str, dict[str, np.ndarray]]:
    """Figure 2: per-part error curves on srnn8, one entry per labelled run."""
    did = data_id(root)
    out = {}
    for label, run in runs.items():
        data = run_eval_data(run, root, action)
        predict = run_predictor(run, did, iteration, device)
        ev = evaluate(data, action, "srnn8", run.t_out, predict)
        out[label] = ev.part_curves(get_partition(run.dataset, "five"))
    return out


def mean_abs_delta(df: pd.DataFrame, method: str = METHOD) -> dict[str, float]:
    """Per dataset: mean |ours - paper| over the actions that have both (no aggregates)."""
    sel = df[(df["method"] == method) & ~df["action"].isin(["average", "std"]) & df["delta"].notna()]
    return {d: round(float(g["delta"].abs().mean()), 3) for d, g in sel.groupby("dataset", sort=False)}


def training_logs(runs: list[RunConfig], root: str | Path) -> dict[str, pd.DataFrame]:
    did = data_id(root)
    out = {}
    for run in runs:
        path = run_dir(run, did) / "log.csv"
        if path.is_file():
            out[f"{run.dataset}/{run.action} T={run.t_out}"] = pd.read_csv(path)
    return out


def variant_table() -> pd.DataFrame:
    """Every named SkelNet configuration with its parameter count on both datasets."""
    rows = []
    for name, cfg in VARIANTS.items():
        counts = {d: parameter_count(name, d) for d in ("h36m", "cmu")}
        rows.append({"variant": name, "partition": cfg.partition, "branch_dims": cfg.branch_dims,
                     "activation": cfg.activation, "dropout": cfg.dropout, "final_act": cfg.final_act,
                     "residual": cfg.residual, "long_prior": cfg.long_prior,
                     "params_h36m": counts["h36m"], "params_cmu": counts["cmu"]})
    return pd.DataFrame(rows).set_index("variant")


SELECTED = "SkelNet (test-set selection)"


def test_selection_table(table: str, runs: list[RunConfig], root: str | Path,
                         avail: dict[str, list[str]], snapshots: tuple[int, ...], metric: str,
                         device: str = "cpu") -> pd.DataFrame:
    """The official code's practice, for comparison only: per action, the snapshot with the
    lowest srnn8 error. It selects on the test set, so it is never a headline number."""
    rows = []
    best: dict = {}
    for it in snapshots:
        for (run, action), ev in evaluate_runs(runs, root, avail, it, "srnn8", device).items():
            value = ev.summary()[metric]
            if (run.dataset, action) not in best or value < best[(run.dataset, action)][0]:
                best[(run.dataset, action)] = (value, it, len(ev.windows))
    for (dataset, action), (value, it, n) in best.items():
        rows += summary_rows(dataset, "srnn8", SELECTED, action, {metric: value}, runs[0].t_out, n,
                             (metric,), note=f"best of snapshots {list(snapshots)} on the TEST set: "
                                             f"iteration {it} (optimistic, not a result)")
    return attach_paper(with_aggregates(rows), table, {SELECTED: "SkelNet"},
                        real_data=not is_synthetic(root))
