"""Which runs each table needs, and evaluating methods into tidy rows.

A table is a list of runs plus a layout of rows; notebooks ask for a table's runs, train
what is not cached, and evaluate. Nothing here knows how training is executed.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import pandas as pd

from .baselines import zero_velocity
from .data.check import evaluable_actions
from .data.dataset import load
from .data.io import DataError
from .data.specs import CMU, H36M, get_spec
from .data.synthetic import is_synthetic
from .evaluation import evaluate
from .runs import POOLED, RunConfig
from .tables import attach_paper, summary_rows, with_aggregates

LONG, SHORT = 25, 10


def available(root: str | Path) -> dict[str, list[str]]:
    """Evaluable actions per dataset found under ``root`` (a dataset absent -> not listed)."""
    out = {}
    for spec in (H36M, CMU):
        try:
            out[spec.name] = evaluable_actions(spec, root)
        except DataError:
            continue
    return out


def skelnet_runs(avail: dict[str, list[str]], seeds: tuple[int, ...]) -> list[RunConfig]:
    """Every run of the SkelNet tables (1a, 1b, 2) and Figure 2.

    H3.6M: one model per evaluable action with that action's statistics (the official
    regime). CMU: one model on all eight actions with pooled statistics (Li et al.'s
    regime; the only way washwindow, which has no training file here, can be evaluated).
    """
    runs: list[RunConfig] = []
    for seed in seeds:
        for t_out in (LONG, SHORT):
            runs += [RunConfig("h36m", a, t_out, seed=seed) for a in avail.get("h36m", [])]
            if avail.get("cmu"):
                runs.append(RunConfig("cmu", POOLED, t_out, stats="pooled", seed=seed))
        if "eating" in avail.get("h36m", []):
            runs.append(RunConfig("h36m", "eating", LONG, variant="no_branches", seed=seed))
    return runs


SHORT_METRICS = ("80ms", "160ms", "240ms", "320ms", "400ms", "MoF10")
LONG_METRICS = ("560ms", "1000ms", "MoF25")


def eval_data(dataset: str, root: str | Path, action: str):
    """The data an action is evaluated with: H3.6M per-action statistics (the official
    regime), CMU pooled statistics (Li et al.). Cached per process."""
    return _eval_data(dataset, str(root), action)


@lru_cache(maxsize=64)
def _eval_data(dataset: str, root: str, action: str):
    spec = get_spec(dataset)
    if dataset == "cmu":
        return load(spec, root, evaluable_actions(spec, root), stats="pooled")
    return load(spec, root, action, stats="per_action")


def zero_velocity_table(root: str | Path, avail: dict[str, list[str]],
                        protocols: tuple[str, ...]) -> pd.DataFrame:
    """Zero-velocity on every evaluable action: 80-400 ms and MoF10 at T = 10, 560/1000 ms
    and MoF25 at T = 25 (the horizons the two test sets are defined for)."""
    rows = []
    for dataset, actions in avail.items():
        for action in actions:
            data = eval_data(dataset, root, action)
            for protocol in protocols:
                for t_out, metrics in ((SHORT, SHORT_METRICS), (LONG, LONG_METRICS)):
                    ev = evaluate(data, action, protocol, t_out, zero_velocity)
                    rows += summary_rows(dataset, protocol, "zero-velocity", action, ev.summary(),
                                         t_out, len(ev.windows), metrics)
    return attach_paper(with_aggregates(rows), "zero_velocity", {"zero-velocity": "zero-velocity"},
                        real_data=not is_synthetic(root))
