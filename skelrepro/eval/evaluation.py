"""Evaluating a predictor on a named test protocol: windows -> predictions -> errors.

A predictor maps observed frames (W, 50, dim), normalized, to ``t_out`` predicted frames
(W, t_out, dim), normalized. Zero-velocity, SkelNet and every later model are predictors,
so they are all scored by exactly the same code.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from skelrepro.data.dataset import MotionData
from skelrepro.data.parts import Partition
from skelrepro.eval.metrics import euler_errors, summarize
from skelrepro.eval.protocol import SOURCE_LEN, Windows, window_frames, windows_for

Predictor = Callable[[np.ndarray, int], np.ndarray]
TEST_NOISE_SEED = 987654321


@dataclass
class Evaluation:
    data: MotionData
    windows: Windows
    observed: np.ndarray  # (W, 50, C) raw observed frames (clean)
    target: np.ndarray  # (W, T, C) raw ground truth
    pred: np.ndarray  # (W, T, C) raw prediction
    errors: np.ndarray  # (W, T) Euler error per window and frame

    def summary(self) -> dict[str, float]:
        return summarize(self.errors)

    def curve(self) -> np.ndarray:
        return self.errors.mean(axis=0)

    def part_curves(self, partition: Partition) -> dict[str, np.ndarray]:
        """Per-frame error restricted to each body part (and 'complete')."""
        spec = self.data.spec.euler
        out = {"complete": self.curve()}
        for g, name in enumerate(partition.names):
            errs = euler_errors(self.pred, self.target, spec, self.observed, partition.metric_dims(g))
            out[name] = errs.mean(axis=0)
        return out


def test_noise(n_windows: int, t_out: int, dim: int, std: float) -> np.ndarray:
    """The fixed test noise of the official code: (W, 49 + t_out, dim), encoder then decoder."""
    rng = np.random.RandomState(TEST_NOISE_SEED)
    out = []
    for _ in range(n_windows):
        enc = rng.normal(0.0, std, (SOURCE_LEN - 1, dim))
        dec = rng.normal(0.0, std, (t_out, dim))
        out.append(np.concatenate([enc, dec]))
    return np.stack(out)


def evaluate(
    data: MotionData,
    action: str,
    protocol: str,
    t_out: int,
    predict: Predictor,
    noise_std: float = 0.0,
    span: int | None = None,
) -> Evaluation:
    """Score ``predict`` on ``action``'s windows of ``protocol`` at horizon ``t_out``: a test
    protocol, or ``val`` / ``train`` for the held-out / training sequences (``span``: see
    protocol.test_windows)."""
    windows = windows_for(data, action, protocol, t_out, span)
    norm = data.normalize(window_frames(data, windows))
    observed = norm[:, :SOURCE_LEN].copy()
    if noise_std:
        # inputs: 49 encoder frames, then decoder input 0 = the last observed frame
        observed += test_noise(len(windows), t_out, data.dim, noise_std)[:, :SOURCE_LEN]
    pred_norm = np.asarray(predict(observed, t_out), dtype=np.float64)
    if pred_norm.shape != (len(windows), t_out, data.dim):
        raise ValueError(f"predictor returned {pred_norm.shape}, expected "
                         f"{(len(windows), t_out, data.dim)}")
    pred = data.unnormalize(pred_norm)
    target = data.unnormalize(norm[:, SOURCE_LEN:])
    obs_raw = data.unnormalize(norm[:, :SOURCE_LEN])
    errors = euler_errors(pred, target, data.spec.euler, observed=obs_raw)
    return Evaluation(data, windows, obs_raw, target, pred, errors)
