"""The Euler-angle error's steps, written plainly for notebook 01, which sums one frame's
error joint by joint with them beside the library's number.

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

from skelrepro.data.specs import EulerSpec
from skelrepro.eval.metrics import FLOAT32_EPS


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


def to_euler(frame: np.ndarray, spec: EulerSpec, prediction: bool = False) -> np.ndarray:
    """One raw frame (C,) as Euler angles, joint by joint (each exp-map triplet through
    Rodrigues' formula, then the SRNN angles). The global translation and rotation (dims
    0-5) are zeroed: never scored (a prediction's only where the dataset's code does so)."""
    out = np.array(frame, dtype=np.float64)
    for j in range(spec.first_triplet, len(out) - 2, 3):
        out[j:j + 3] = euler_angles(rodrigues(out[j:j + 3], spec.rodrigues_eps))
    if not prediction or spec.zero_prediction_globals:
        out[:6] = 0.0
    return out


def scored(truth: np.ndarray, observed: np.ndarray | None = None) -> np.ndarray:
    """(C,) which Euler angles count: those the ground truth moves (std over its frames,
    and over the observed ones where given, > 1e-4); zeroed globals never do."""
    frames = truth if observed is None else np.concatenate([observed, truth])
    return frames.std(axis=0) > 1e-4
