"""Notebook 05: the ablations (Table 3) and how much 8 windows can say."""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.eval.compare import gap, side
from skelrepro.eval.evaluation import evaluate
from skelrepro.experiments.evaldata import eval_data
from skelrepro.models.zero_velocity import zero_velocity


def constant_velocity(observed: np.ndarray, t_out: int) -> np.ndarray:
    """Continue the last observed velocity: x_{t+1} = x_t + (x_t - x_{t-1})."""
    step = observed[:, -1] - observed[:, -2]
    return observed[:, -1:] + step[:, None] * np.arange(1, t_out + 1)[None, :, None]


def interval_width(ctx, dataset: str) -> pd.DataFrame:
    """Exercise 5.1: zero-velocity against constant velocity on every action, on 8 and on
    256 windows: the difference and its 95% window-bootstrap interval. The interval on 8
    windows is the one the paper's claims would need to clear."""
    rows = []
    for protocol in ("srnn8", "win256"):
        zv, cv = {}, {}
        for action in ctx.avail[dataset]:
            data = eval_data(dataset, ctx.root, action)
            zv[(dataset, action)] = evaluate(data, action, protocol, 25, zero_velocity)
            cv[(dataset, action)] = evaluate(data, action, protocol, 25, constant_velocity)
        d = gap(side(zv), side(cv))
        rows.append({"protocol": protocol, **d, "width": d["ci_high"] - d["ci_low"]})
    return pd.DataFrame(rows)


def rows_ahead_of_zero_velocity(table3: pd.DataFrame, protocol: str = "srnn8") -> pd.DataFrame:
    """Exercise 5.2: from Table 3's CSV, each row's average against zero-velocity's, per
    dataset: how far ahead (> 0) or behind each variant is at this budget."""
    avg = table3[(table3["action"] == "average") & (table3["protocol"] == protocol)]
    zv = avg[avg["method"].str.startswith("zero-velocity")].set_index("dataset")["value"]
    rows = avg[~avg["method"].str.startswith("zero-velocity")]
    return rows.assign(ahead=rows["dataset"].map(zv) - rows["value"])[["dataset", "method", "value", "ahead"]]
