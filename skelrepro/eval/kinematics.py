"""Forward kinematics: exp-map frames -> 3D joint positions, for both skeletons.

Parents and bone offsets are the public constants of the reference code (Martinez et al.
for H3.6M, Li et al. for CMU). Row-vector convention, as there: a child's position is
``offset @ R_parent + p_parent`` and its global rotation ``R_local @ R_parent``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skelrepro.eval.metrics import expmap_to_rotmat


@dataclass(frozen=True)
class Skeleton:
    name: str
    parents: tuple[int, ...]
    offsets: np.ndarray  # (J, 3) bone offsets from the parent, in the files' units

    @property
    def n_joints(self) -> int:
        return len(self.parents)

    def bones(self) -> list[tuple[int, int]]:
        """(parent, child) pairs of non-zero length, for drawing."""
        return [(p, j) for j, p in enumerate(self.parents)
                if p >= 0 and np.linalg.norm(self.offsets[j]) > 1e-6]


_H36M_OFFSETS = [
    0, 0, 0, -132.948591, 0, 0, 0, -442.894612, 0, 0, -454.206447, 0, 0, 0, 162.767078,
    0, 0, 74.999437, 132.948826, 0, 0, 0, -442.894413, 0, 0, -454.206590, 0, 0, 0,
    162.767426, 0, 0, 74.999948, 0, 0.1, 0, 0, 233.383263, 0, 0, 257.077681, 0, 0,
    121.134938, 0, 0, 115.002227, 0, 0, 257.077681, 0, 0, 151.034226, 0, 0, 278.882773,
    0, 0, 251.733451, 0, 0, 0, 0, 0, 0, 99.999627, 0, 100.000188, 0, 0, 0, 0, 0,
    257.077681, 0, 0, 151.031437, 0, 0, 278.892924, 0, 0, 251.728680, 0, 0, 0, 0, 0, 0,
    99.999888, 0, 137.499922, 0, 0, 0, 0,
]

_CMU_OFFSETS = [
    0, 0, 0, 0, 0, 0, 1.65674, -1.80282, 0.62477, 2.5972, -7.13576, 0, 2.49236, -6.8477,
    0, 0.19704, -0.54136, 2.14581, 0, 0, 1.11249, 0, 0, 0, -1.6107, -1.80282, 0.62476,
    -2.59502, -7.12977, 0, -2.4678, -6.78024, 0, -0.23024, -0.63258, 2.13368, 0, 0,
    1.11569, 0, 0, 0, 0.01961, 2.0545, -0.14112, 0.01021, 2.06436, -0.05921, 0, 0, 0,
    0.00713, 1.56711, 0.14968, 0.03429, 1.56041, -0.10006, 0.01305, 1.6256, -0.05265, 0,
    0, 0, 3.54205, 0.90436, -0.17364, 4.86513, 0, 0, 3.35554, 0, 0, 0, 0, 0, 0.66117, 0,
    0, 0.53306, 0, 0, 0, 0, 0, 0.5412, 0, 0.5412, 0, 0, 0, -3.49802, 0.75994, -0.32616,
    -5.02649, 0, 0, -3.36431, 0, 0, 0, 0, 0, -0.73041, 0, 0, -0.58887, 0, 0, 0, 0, 0,
    -0.59786, 0, 0.59786,
]

H36M_SKELETON = Skeleton(
    "h36m",
    (-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 12, 16, 17, 18, 19, 20, 19, 22,
     12, 24, 25, 26, 27, 28, 27, 30),
    np.asarray(_H36M_OFFSETS, dtype=np.float64).reshape(-1, 3),
)

CMU_SKELETON = Skeleton(
    "cmu",
    (-1, 0, 1, 2, 3, 4, 5, 0, 7, 8, 9, 10, 11, 0, 13, 14, 15, 16, 17, 18, 15, 20, 21, 22,
     23, 24, 25, 23, 27, 15, 29, 30, 31, 32, 33, 34, 32, 36),
    70.0 * np.asarray(_CMU_OFFSETS, dtype=np.float64).reshape(-1, 3),
)

SKELETONS = {"h36m": H36M_SKELETON, "cmu": CMU_SKELETON}


def forward_kinematics(frames: np.ndarray, skeleton: Skeleton, translate: bool = False) -> np.ndarray:
    """Raw exp-map frames (..., 3 + 3J) -> joint positions (..., J, 3).

    Joint j's rotation is at columns 3 + 3j .. 5 + 3j (joint 0 = root). With
    ``translate`` the root moves by columns 0-2; by default it stays at the origin,
    as in the usual pose visualizations.
    """
    frames = np.asarray(frames, dtype=np.float64)
    n = skeleton.n_joints
    if frames.shape[-1] != 3 + 3 * n:
        raise ValueError(f"{skeleton.name}: expected {3 + 3 * n} columns, got {frames.shape[-1]}")
    local = expmap_to_rotmat(frames[..., 3:].reshape(frames.shape[:-1] + (n, 3)))
    pos = np.zeros(frames.shape[:-1] + (n, 3))
    rot = np.zeros(frames.shape[:-1] + (n, 3, 3))
    for j, p in enumerate(skeleton.parents):
        if p < 0:
            pos[..., j, :] = skeleton.offsets[j] + (frames[..., :3] if translate else 0.0)
            rot[..., j, :, :] = local[..., j, :, :]
        else:
            pos[..., j, :] = np.einsum("i,...ij->...j", skeleton.offsets[j], rot[..., p, :, :]) + pos[..., p, :]
            rot[..., j, :, :] = local[..., j, :, :] @ rot[..., p, :, :]
    return pos
