"""Body-part partitions of the used dims, as data.

SkelNet's branches and the per-part error (the paper's Figure 2) read the same lists.
Indices are positions in the used-dims vector (54 for H3.6M, 70 for CMU). The H3.6M
five-part split is the official code's (global dims inside the first leg branch); the
CMU split is derived the same way (docs/protocol.md#body-parts); UD / LR are the Table 3 regroupings.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skelrepro.data.specs import DATASETS


def _r(a: int, b: int) -> tuple[int, ...]:
    return tuple(range(a, b))


@dataclass(frozen=True)
class Partition:
    name: str
    dataset: str
    names: tuple[str, ...]
    groups: tuple[tuple[int, ...], ...]

    @property
    def dim(self) -> int:
        return len(DATASETS[self.dataset].used_dims)

    def metric_dims(self, group: int) -> np.ndarray:
        """Raw columns (whole exp-map / Euler triplets) of the joints a group covers."""
        used = np.asarray(DATASETS[self.dataset].used_dims)[list(self.groups[group])]
        joints = np.unique(used // 3)
        return np.concatenate([np.arange(3 * j, 3 * j + 3) for j in joints])


_H36M = {
    "right_leg": _r(0, 14),  # includes root translation + rotation, as the official code
    "left_leg": _r(14, 22),
    "torso": _r(22, 34),
    "left_arm": _r(34, 44),
    "right_arm": _r(44, 54),
}
_CMU = {
    "left_leg": _r(0, 16),  # the first leg chain, with the global dims
    "right_leg": _r(16, 26),
    "torso": _r(26, 44),
    "left_arm": _r(44, 57),
    "right_arm": _r(57, 70),
}
_FIRST_LEG = {"h36m": "right_leg", "cmu": "left_leg"}


def _make(dataset: str, name: str, groups: dict[str, tuple[int, ...]]) -> Partition:
    return Partition(name, dataset, tuple(groups), tuple(tuple(sorted(g)) for g in groups.values()))


def _partitions(dataset: str, five: dict[str, tuple[int, ...]]) -> dict[str, Partition]:
    first = _FIRST_LEG[dataset]
    second = "left_leg" if first == "right_leg" else "right_leg"
    arm_first, arm_second = first.replace("leg", "arm"), second.replace("leg", "arm")
    dim = len(DATASETS[dataset].used_dims)
    return {
        "five": _make(dataset, "five", five),
        "ud": _make(dataset, "ud", {
            "legs": five[first] + five[second], "torso": five["torso"],
            "arms": five["left_arm"] + five["right_arm"],
        }),
        "lr": _make(dataset, "lr", {
            first.split("_")[0]: five[first] + five[arm_first], "torso": five["torso"],
            second.split("_")[0]: five[second] + five[arm_second],
        }),
        "whole": _make(dataset, "whole", {"whole": _r(0, dim)}),
    }


PARTITIONS = {"h36m": _partitions("h36m", _H36M), "cmu": _partitions("cmu", _CMU)}


def get_partition(dataset: str, name: str) -> Partition:
    try:
        return PARTITIONS[dataset][name]
    except KeyError:
        raise ValueError(f"unknown partition {name!r} for {dataset!r}; known: "
                         f"{', '.join(PARTITIONS.get(dataset, {}))}") from None
