"""Sequences at 25 fps, normalization statistics and the used dims of one dataset.

Statistics follow Martinez et al. exactly (docs/protocol.md#normalisation-statistics): mean
and population std over the concatenated *full-rate* training files of the actions the
statistics are taken over; dims with std < 1e-4 are dropped (their std set to 1).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from skelrepro.data.io import DataError, find_motion_file, read_motion_file
from skelrepro.data.specs import DatasetSpec, SeqId

StatsMode = Literal["per_action", "pooled"]
STD_EPS = 1e-4
STANDARD_RATE = 2  # every 2nd row of the recorded files (Human3.6M: 50 Hz): the 25 fps every protocol labels


@dataclass
class MotionData:
    """Train and test sequences of some actions, with the statistics to normalize them.

    ``train`` and ``test`` map a sequence id to its raw 25 fps frames (frames, n_cols).
    ``missing`` lists training files that were absent (the model trains on the rest).
    ``val`` holds the training sequences held out for validation (``load(holdout=True)``).
    ``resampled`` holds training sequences at other row rates, {(id, rate): frames}: the
    official code's speed augmentation (``load(train_rates=(1, 2, 3))``).
    """

    spec: DatasetSpec
    folder: Path
    actions: tuple[str, ...]
    stats_mode: StatsMode
    train: dict[SeqId, np.ndarray]
    test: dict[SeqId, np.ndarray]
    mean: np.ndarray
    std: np.ndarray
    used: np.ndarray
    missing: list[Path] = field(default_factory=list)
    val: dict[SeqId, np.ndarray] = field(default_factory=dict)
    resampled: dict[tuple[SeqId, int], np.ndarray] = field(default_factory=dict)

    @property
    def dim(self) -> int:
        return len(self.used)

    def normalize(self, x: np.ndarray) -> np.ndarray:
        """Raw (..., n_cols) -> normalized used dims (..., dim)."""
        return ((x - self.mean) / self.std)[..., self.used]

    def unnormalize(self, xn: np.ndarray) -> np.ndarray:
        """Normalized used dims (..., dim) -> raw (..., n_cols); dropped dims become the mean."""
        full = np.zeros(xn.shape[:-1] + (self.spec.n_cols,), dtype=np.float64)
        full[..., self.used] = xn
        return full * self.std + self.mean

    def train_ids(self, action: str | None = None) -> list[SeqId]:
        return [k for k in self.train if action is None or k[1] == action]


def load_sequence(spec: DatasetSpec, root: str | Path, group: str, action: str,
                  index: int) -> np.ndarray:
    """One raw 25 fps sequence, e.g. ("S5", "walking", 1) or ("test", "walking", 1)."""
    spec.check_action(action)
    groups = spec.train_groups + spec.test_groups
    if group not in groups:
        raise DataError(f"unknown {spec.title} subject/split {group!r}; known: {', '.join(groups)}")
    data, path = _read(spec, spec.locate(root), (group, action, index))
    if data is None:
        raise DataError(f"{path}: file not found")
    return data[::STANDARD_RATE]


def _read(spec: DatasetSpec, folder: Path, seq: SeqId) -> tuple[np.ndarray | None, Path]:
    stem = spec.stem(folder, seq)
    path = find_motion_file(stem)
    if path is None:
        return None, stem.with_name(stem.name + ".txt[.gz]")
    return read_motion_file(path, spec.n_cols), path


def load(
    spec: DatasetSpec,
    root: str | Path,
    actions: str | list[str] | tuple[str, ...],
    stats: StatsMode = "per_action",
    require_test: bool = True,
    holdout: bool = False,
    train_rates: tuple[int, ...] = (STANDARD_RATE,),
) -> MotionData:
    """Load the actions' train and test sequences and their normalization statistics.

    ``stats="per_action"`` takes statistics over the training files of ``actions``
    (SkelNet's regime when one action is given); ``"pooled"`` over every action of the
    dataset (Martinez's multi-action regime). A missing test file raises DataError when
    ``require_test`` (the evaluation needs it); missing training files are recorded.

    ``holdout=True`` carves a validation split from the training data: the first present
    training sequence of every action leaves ``train`` for ``val`` and the statistics, so
    nothing about it reaches the model (the test files stay untouched).

    ``train_rates``: the row rates training sequences are taken at. ``(1, 2, 3)`` is the
    official SkelNet loader's speed augmentation (``data_aug=0``): every file also at full
    rate (motion at half speed) and every 3rd row (1.5x); test files and statistics stay at
    the standard rate.
    """
    actions = (actions,) if isinstance(actions, str) else tuple(actions)
    if not actions:
        raise DataError("no actions given")
    for action in actions:
        spec.check_action(action)
    if stats not in ("per_action", "pooled"):
        raise DataError(f"unknown stats mode {stats!r}; use 'per_action' or 'pooled'")
    if STANDARD_RATE not in train_rates or any(r < 1 for r in train_rates):
        raise DataError(f"training rates {train_rates} must be positive and include the "
                        f"standard {STANDARD_RATE}")
    folder = spec.locate(root)

    missing: list[Path] = []
    stats_actions = spec.actions if stats == "pooled" else actions
    full_rate: list[np.ndarray] = []
    train: dict[SeqId, np.ndarray] = {}
    val: dict[SeqId, np.ndarray] = {}
    resampled: dict[tuple[SeqId, int], np.ndarray] = {}
    for action in stats_actions:
        held_one = False
        for seq in spec.train_ids(action):
            data, path = _read(spec, folder, seq)
            if data is None:
                missing.append(path)
                continue
            if holdout and not held_one:
                held_one = True
                if action in actions:
                    val[seq] = data[::STANDARD_RATE]
                continue
            full_rate.append(data)
            if action in actions:
                train[seq] = data[::STANDARD_RATE]
                for rate in sorted(set(train_rates) - {STANDARD_RATE}):
                    resampled[(seq, rate)] = data[::rate]
    if not train:
        besides = f" besides the held-out {', '.join(map(str, val))}" if val else ""
        raise DataError(
            f"{folder}: no training file found for {', '.join(actions)}{besides} "
            f"(looked for e.g. {missing[0] if missing else '?'})"
        )

    test: dict[SeqId, np.ndarray] = {}
    for action in actions:
        for seq in spec.test_ids(action):
            data, path = _read(spec, folder, seq)
            if data is None:
                if require_test:
                    raise DataError(
                        f"{path}: missing test file; {spec.title} '{action}' cannot be "
                        "evaluated under the standard protocol"
                    )
                missing.append(path)
                continue
            test[seq] = data[::STANDARD_RATE]

    mean, std, used = normalization_stats(np.concatenate(full_rate, axis=0))
    if tuple(used) != spec.used_dims:
        raise DataError(
            f"{folder}: {len(used)} dims vary in the training data of {', '.join(stats_actions)}, "
            f"the standard {spec.title} protocol uses {len(spec.used_dims)}; "
            "the files are not the standard release"
        )
    return MotionData(spec, folder, actions, stats, train, test, mean, std, used, missing, val,
                      resampled)


def normalization_stats(frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-dim mean, std (ddof 0, set to 1 where < 1e-4) and the indices of the kept dims."""
    mean = frames.mean(axis=0)
    std = frames.std(axis=0)
    used = np.flatnonzero(std >= STD_EPS)
    std = np.where(std < STD_EPS, 1.0, std)
    return mean, std, used
