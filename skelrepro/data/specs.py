"""The two datasets as data: file layout, actions, splits, used dims and metric flavour.

Everything that differs between Human3.6M (Martinez / SRNN protocol) and the CMU subset
(Li et al.'s CSS protocol) lives here, so loaders, windows and metrics stay generic.
See docs/protocol.md#human36m, #cmu-mocap and #the-test-windows.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from skelrepro.data.io import DataError

# A sequence is named (group, action, index): ("S5", "walking", 1) or ("test", "walking", 1).
SeqId = tuple[str, str, int]


@dataclass(frozen=True)
class EulerSpec:
    """How the Euler-angle error is computed for one dataset (docs/protocol.md#cmu-differences)."""

    first_triplet: int  # first dim converted exp-map -> Euler (3: skip translation; 0: all)
    rodrigues_eps: str  # "add": theta + eps (Martinez) ; "max": max(theta, eps) (CSS)
    zero_prediction_globals: bool  # CSS also zeroes dims 0:6 of the prediction
    std_over_window: bool  # CSS selects dims by std over observed + target GT


@dataclass(frozen=True)
class DatasetSpec:
    name: str
    title: str
    n_cols: int
    actions: tuple[str, ...]
    used_dims: tuple[int, ...]
    train_groups: tuple[str, ...]
    test_groups: tuple[str, ...]
    sub_indices: tuple[int, ...]  # which sequence numbers exist per (group, action)
    euler: EulerSpec
    train_start_low: int  # lower bound of training window starts
    test_start_low: int  # lower bound of test window starts
    test_bound_depends_on_horizon: bool  # CMU: randint bound uses 50 + T_out, H3.6M: 150
    subdir: str  # where the layout lives under a data root

    def locate(self, root: str | Path) -> Path:
        """Find this dataset's folder under ``root`` (the root itself also works)."""
        root = Path(root)
        if not root.exists():
            raise DataError(f"{root}: data folder not found")
        if not root.is_dir():
            raise DataError(f"{root}: not a folder")
        for candidate in (root / self.subdir, root / Path(self.subdir).name, root):
            if all((candidate / g).is_dir() for g in self.test_groups):
                return candidate
        raise DataError(
            f"{root}: no {self.title} layout found (expected {root / self.subdir}/"
            f"{self.example_path()})"
        )

    def test_span(self, t_out: int) -> int:
        """Frames a test-window draw reserves after its start: 50 + T_out for CMU (CSS),
        150 for H3.6M (the SRNN bound: 50 observed + 100, whatever the horizon)."""
        return 50 + t_out if self.test_bound_depends_on_horizon else 150

    def min_test_frames(self, horizons: tuple[int, ...] = (10, 25)) -> int:
        """The shortest test sequence (25 fps frames) the protocol can draw from."""
        return max(self.test_start_low + self.test_span(t) + 1 for t in horizons)

    def stem(self, folder: Path, seq: SeqId) -> Path:
        group, action, index = seq
        if self.name == "h36m":
            return folder / group / f"{action}_{index}"
        return folder / group / action / f"{action}_{index}"

    def example_path(self) -> str:
        return "S5/walking_1.txt[.gz]" if self.name == "h36m" else "test/walking/walking_1.txt[.gz]"

    def check_action(self, action: str) -> None:
        if action not in self.actions:
            raise DataError(
                f"unknown {self.title} action {action!r}; known: {', '.join(self.actions)}"
            )

    def train_ids(self, action: str) -> list[SeqId]:
        self.check_action(action)
        return [(g, action, i) for g in self.train_groups for i in self.sub_indices]

    def test_ids(self, action: str) -> list[SeqId]:
        self.check_action(action)
        subs = self.sub_indices if self.name == "h36m" else (1,)
        return [(g, action, i) for g in self.test_groups for i in subs]


H36M_ACTIONS = (
    "walking", "eating", "smoking", "discussion", "directions", "greeting", "phoning",
    "posing", "purchases", "sitting", "sittingdown", "takingphoto", "waiting",
    "walkingdog", "walkingtogether",
)

H36M_USED_DIMS = (
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 13, 14, 15, 21, 22, 23, 24, 27, 28, 29, 30,
    36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 51, 52, 53, 54, 55, 56, 57, 60, 61, 62,
    75, 76, 77, 78, 79, 80, 81, 84, 85, 86,
)

CMU_ACTIONS = (
    "walking", "running", "directing_traffic", "soccer", "basketball", "washwindow",
    "jumping", "basketball_signal",
)

CMU_USED_DIMS = (
    0, 1, 2, 3, 4, 5, 9, 10, 11, 12, 13, 15, 16, 17, 18, 19, 27, 28, 29, 30, 31, 33, 34, 35,
    36, 37, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59,
    66, 67, 68, 70, 71, 72, 75, 76, 77, 80, 84, 85, 86, 93, 94, 95, 97, 98, 99, 102, 103,
    104, 107, 111, 112, 113,
)

H36M = DatasetSpec(
    name="h36m",
    title="Human3.6M",
    n_cols=99,
    actions=H36M_ACTIONS,
    used_dims=H36M_USED_DIMS,
    train_groups=("S1", "S6", "S7", "S8", "S9", "S11"),
    test_groups=("S5",),
    sub_indices=(1, 2),
    euler=EulerSpec(first_triplet=3, rodrigues_eps="add", zero_prediction_globals=False,
                    std_over_window=False),
    train_start_low=16,
    test_start_low=16,
    test_bound_depends_on_horizon=False,
    subdir="h3.6m/dataset",
)

CMU = DatasetSpec(
    name="cmu",
    title="CMU mocap",
    n_cols=117,
    actions=CMU_ACTIONS,
    used_dims=CMU_USED_DIMS,
    train_groups=("train",),
    test_groups=("test",),
    sub_indices=(1, 2, 3, 4, 5),
    euler=EulerSpec(first_triplet=0, rodrigues_eps="max", zero_prediction_globals=True,
                    std_over_window=True),
    train_start_low=0,
    test_start_low=0,
    test_bound_depends_on_horizon=True,
    subdir="cmu_mocap",
)

DATASETS = {"h36m": H36M, "cmu": CMU}


def get_spec(name: str) -> DatasetSpec:
    try:
        return DATASETS[name]
    except KeyError:
        raise DataError(f"unknown dataset {name!r}; known: {', '.join(DATASETS)}") from None
