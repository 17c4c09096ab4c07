"""Exported predictions: every scored window's raw exp-map prediction beside its ground
truth, so anyone can re-score a table row without the models (``rescore``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skelrepro.data.specs import get_spec
from skelrepro.eval.metrics import euler_errors, summarize
from skelrepro.reporting import paper as paper_numbers
from skelrepro.reporting.names import METHOD, ZERO_VELOCITY, method_of


def export_predictions(evals: dict, out_dir: str | Path, table: str,
                       method: str | None = None) -> list[Path]:
    """results/predictions/<table>/<dataset>_<action>_seed<s>.npz: raw exp-map predictions
    (float32) with the ground truth, the observed frames, the window starts and the training
    seed, for re-scoring against that seed's row of the table.
    ``evals``: {(run, action): Evaluation}; ``method`` names them all (default: method_of)."""
    folder = Path(out_dir) / "predictions" / table
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.npz"):  # the folder is this table's: no file of an older run stays
        old.unlink()
    paths = []
    for (run, action), ev in evals.items():
        tag = "" if (method or method_of(run) == METHOD) else "_per_action"
        method_name = method or method_of(run)
        path = folder / f"{run.dataset}_{action}{tag}_seed{run.seed}.npz"
        np.savez_compressed(
            path, prediction=ev.pred.astype(np.float32), ground_truth=ev.target.astype(np.float32),
            observed=ev.observed.astype(np.float32), starts=ev.windows.starts,
            sequences=np.array(["/".join(map(str, s)) for s in ev.windows.seqs]),
            dataset=run.dataset, action=action, protocol=ev.windows.protocol, method=method_name,
            seed=run.seed)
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
        for method, zv in ((METHOD, False), (ZERO_VELOCITY, True)):
            every, cut = (rescore(path, c, zv)[metric] for c in (None, columns))
            rows.append({"action": action, "method": method, "metric": metric,
                         "every column": every, f"first {columns}": cut, "change": cut - every,
                         "paper SkelNet": paper_numbers.lookup(
                             "table1a" if metric == "MoF25" else "table1b", "cmu", "SkelNet", action, metric)})
    return pd.DataFrame(rows)
