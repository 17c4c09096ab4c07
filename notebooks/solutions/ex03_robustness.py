"""Notebook 03: robustness to input noise (Table 4)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.eval.evaluation import evaluate, test_noise
from skelrepro.experiments.evaldata import eval_data
from skelrepro.experiments.plan import NOISE_LEVELS, noise_std
from skelrepro.models.zero_velocity import zero_velocity


def two_readings(ctx, dataset: str, action: str) -> pd.DataFrame:
    """Exercise 3.1: Table 4's values read as a standard deviation (the code) and as a
    variance (the paper's word): the noise each gives, and zero-velocity's MoF25 under it."""
    data = eval_data(dataset, ctx.root, action)
    rows = []
    for level in NOISE_LEVELS:
        for reading in ("std", "variance"):
            sigma = noise_std(level, reading)
            ev = evaluate(data, action, "srnn8", 25, zero_velocity, sigma)
            rows.append({"level": level, "reading": reading, "std": sigma, "MoF25": ev.summary()["MoF25"]})
    return pd.DataFrame(rows)


def noise_draws(ctx, dataset: str, action: str, std: float = 0.3, fresh: int = 5) -> dict:
    """Exercise 3.2: the official test noise is drawn from a fixed seed, so every method is
    scored on the same noisy windows (two draws are identical). Zero-velocity's MoF25 under
    it, and under ``fresh`` new draws of the same std: their spread is what a new draw
    alone would move a Table 4 number by."""
    data = eval_data(dataset, ctx.root, action)
    identical = np.array_equal(test_noise(8, 25, data.dim, std), test_noise(8, 25, data.dim, std))
    official = evaluate(data, action, "srnn8", 25, zero_velocity, std).summary()["MoF25"]
    values = []
    for seed in range(fresh):
        rng = np.random.default_rng(seed)
        noisy = lambda observed, t: zero_velocity(observed + rng.normal(0.0, std, observed.shape), t)  # noqa: E731
        values.append(evaluate(data, action, "srnn8", 25, noisy).summary()["MoF25"])
    return {"identical": bool(identical), "official": float(official), "fresh": values}
