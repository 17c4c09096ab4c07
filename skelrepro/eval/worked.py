"""The Euler-angle error worked by hand for one frame, step by step, beside the library's.

Each joint's exp-map r (a rotation axis scaled by its angle) becomes a rotation matrix by
Rodrigues' formula, the matrix becomes three Euler angles, and the frame's error is the
Euclidean norm of the difference of the two Euler vectors over the kept dims: the global
translation and rotation (dims 0-5) are never scored, and neither is a dim the ground
truth never moves. The loops here are plain and slow on purpose; the library's
:func:`~skelrepro.eval.metrics.euler_errors` is the vectorized one.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from skelrepro.data.specs import EulerSpec
from skelrepro.eval.metrics import FLOAT32_EPS, euler_errors


def rodrigues(r: np.ndarray, eps_mode: str = "add") -> np.ndarray:
    """R = I + sin(theta) K + (1 - cos(theta)) K^2, K the cross-product matrix of the unit axis."""
    theta = math.sqrt(float(r @ r))
    axis = r / (theta + FLOAT32_EPS if eps_mode == "add" else max(theta, FLOAT32_EPS))
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(theta) * k + (1.0 - math.cos(theta)) * (k @ k)


def euler_angles(rot: np.ndarray) -> np.ndarray:
    """The SRNN convention: E2 = -asin(R02), E1 = atan2(R12, R22), E3 = atan2(R01, R00)
    (the gimbal cases R02 = +-1 aside)."""
    if abs(rot[0, 2]) == 1.0:
        delta = math.atan2(rot[0, 1], rot[0, 2])
        return np.array([delta, math.pi / 2 if rot[0, 2] == -1.0 else -math.pi / 2, 0.0])
    e2 = -math.asin(rot[0, 2])
    c2 = math.cos(e2)
    return np.array([math.atan2(rot[1, 2] / c2, rot[2, 2] / c2), e2,
                     math.atan2(rot[0, 1] / c2, rot[0, 0] / c2)])


def frame_by_hand(target: np.ndarray, pred: np.ndarray, spec: EulerSpec, frame: int,
                  observed: np.ndarray | None = None) -> tuple[pd.DataFrame, float, float]:
    """One window's ``frame``: a row per joint (its exp-maps, Euler angles, kept dims and
    squared difference), the error summed by hand, and the library's number for it.
    ``target``/``pred``: the window's raw frames (T, C); ``observed`` (S, C) where the
    dataset's dims are chosen over the whole window (CMU)."""
    start = spec.first_triplet
    def to_euler(x):
        out = np.array(x, dtype=np.float64)
        for j in range(start, len(out) - 2, 3):
            out[j:j + 3] = euler_angles(rodrigues(out[j:j + 3], spec.rodrigues_eps))
        return out
    gt = np.stack([to_euler(f) for f in target])
    pr = to_euler(pred[frame])
    gt[:, :6] = 0.0
    if spec.zero_prediction_globals:
        pr[:6] = 0.0
    moving = gt
    if spec.std_over_window:
        ob = np.stack([to_euler(f) for f in observed])
        ob[:, :6] = 0.0
        moving = np.concatenate([ob, gt])
    kept = moving.std(axis=0) > 1e-4
    rows, total = [], 0.0
    for j in range(0, target.shape[1], 3):
        sq = float(((gt[frame, j:j + 3] - pr[j:j + 3]) ** 2 * kept[j:j + 3]).sum())
        total += sq
        rows.append({"joint": j // 3, "dims": f"{j}-{j + 2}", "kept": int(kept[j:j + 3].sum()),
                     "exp-map (truth)": np.round(target[frame, j:j + 3], 3),
                     "Euler (truth)": np.round(gt[frame, j:j + 3], 3),
                     "Euler (prediction)": np.round(pr[j:j + 3], 3), "squared difference": sq})
    library = euler_errors(pred[None], target[None], spec,
                           observed=None if observed is None else observed[None])[0, frame]
    return pd.DataFrame(rows), math.sqrt(total), float(library)
