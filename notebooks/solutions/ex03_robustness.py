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


def the_test_noise_is_fixed(windows: int = 8, t_out: int = 25, dim: int = 54, std: float = 0.3) -> bool:
    """Exercise 3.2: the official test noise is drawn from a fixed seed, so every method is
    scored on the same noisy windows: two draws are identical, and unlike a fresh draw."""
    a, b = test_noise(windows, t_out, dim, std), test_noise(windows, t_out, dim, std)
    fresh = np.random.RandomState(1).normal(0.0, std, a.shape)
    return bool(np.array_equal(a, b) and not np.allclose(a, fresh))
