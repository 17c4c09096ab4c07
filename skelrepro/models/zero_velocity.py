"""Training-free baselines, as predictors (see evaluation.Predictor)."""
from __future__ import annotations

import numpy as np


def zero_velocity(observed: np.ndarray, t_out: int) -> np.ndarray:
    """Predict the last observed frame for every future frame (Martinez et al. 2017)."""
    return np.repeat(observed[:, -1:], t_out, axis=1)
