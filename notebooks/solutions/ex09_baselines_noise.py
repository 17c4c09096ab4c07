"""Notebook 09: the baselines under input noise."""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.eval.evaluation import evaluate
from skelrepro.experiments.evaldata import eval_data
from skelrepro.models.nearest import Choice, nearest_neighbour
from skelrepro.models.zero_velocity import zero_velocity


def degradation(ctx, dataset: str, levels=(0.0, 0.1, 0.5), choice: Choice = Choice(1, 5)) -> pd.DataFrame:
    """Exercise 9.1: the nearest neighbour and zero-velocity, long-term MoF averaged over the
    actions, as the noise on the observed frames grows: which one degrades faster?"""
    rows = []
    for level in levels:
        for name in ("nearest neighbour", "zero-velocity"):
            values = []
            for action in ctx.avail[dataset]:
                data = eval_data(dataset, ctx.root, action)
                f = nearest_neighbour(data, action, choice) if name == "nearest neighbour" else zero_velocity
                values.append(evaluate(data, action, "srnn8", 25, f, level).summary()["MoF25"])
            rows.append({"noise": level, "method": name, "MoF25": float(np.mean(values))})
    return pd.DataFrame(rows)


def noise_in_radians(ctx, dataset: str, action: str, std: float = 0.1) -> tuple[float, float]:
    """Exercise 9.2: the noise is added in normalized space; in the data's own units it is
    std times each dim's standard deviation. Its mean over the used dims, measured on a
    draw and computed from the statistics."""
    data = eval_data(dataset, ctx.root, action)
    z = np.random.RandomState(0).normal(0.0, std, (20000, data.dim))
    raw = data.unnormalize(z) - data.unnormalize(np.zeros_like(z))
    measured = float(raw[:, data.used].std(axis=0).mean())
    return measured, float(std * np.asarray(data.std)[data.used].mean())
