"""How fast do the files play? Step periods measured with forward kinematics.

Every paper labels frame t of a prediction (t + 1) * 40 ms, i.e. 25 frames per second after
the every-second-row cut. That holds for Human3.6M (recorded at 50 Hz). For the CMU files
of Li et al. the recording rate is not stated anywhere reliable. A walking person steps at
a fairly stable cadence, so the period of the distance between the two feet, in frames,
tells the frame rate: calibrated on Human3.6M's walking, it gives the rate at which the CMU
files would have to play for their walkers to step at the same cadence.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.data.dataset import load_sequence
from skelrepro.data.io import find_motion_file
from skelrepro.data.specs import get_spec
from skelrepro.eval.kinematics import SKELETONS, forward_kinematics

H36M_FPS = 25  # after the cut: the raw files are 50 Hz (the dataset's documentation)
FEET = {"h36m": (3, 8), "cmu": (4, 10)}  # ankle joints of the two legs


def autocorrelation_period(signal: np.ndarray, shortest: int = 5, min_peak: float = 0.2) -> int | None:
    """The lag of the first autocorrelation peak at or beyond ``shortest`` frames (None if
    no peak reaches ``min_peak``): the period of a roughly periodic signal."""
    s = np.asarray(signal, dtype=np.float64) - np.mean(signal)
    ac = np.correlate(s, s, "full")[len(s) - 1:]
    if ac[0] <= 0:
        return None
    ac /= ac[0]
    for lag in range(shortest, len(ac) - 1):
        if ac[lag] > ac[lag - 1] and ac[lag] >= ac[lag + 1] and ac[lag] >= min_peak:
            return lag
    return None


def step_period(frames: np.ndarray, dataset: str) -> int | None:
    """Frames per step (half a gait cycle) of one raw sequence at the protocol's rate: the
    period of the distance between the ankles."""
    pos = forward_kinematics(frames, SKELETONS[dataset])
    a, b = FEET[dataset]
    return autocorrelation_period(np.linalg.norm(pos[:, a] - pos[:, b], axis=-1))


def step_periods(root, dataset: str, action: str) -> pd.DataFrame:
    """Step period of every file of ``action`` (train and test) that is present (a missing
    file is not measured; a corrupt one raises DataError naming it)."""
    spec = get_spec(dataset)
    folder = spec.locate(root)
    rows = []
    for group, _, index in spec.train_ids(action) + spec.test_ids(action):
        if find_motion_file(spec.stem(folder, (group, action, index))) is None:
            continue
        seq = load_sequence(spec, root, group, action, index)
        rows.append({"dataset": dataset, "action": action, "file": f"{group}/{action}_{index}",
                     "frames": len(seq), "step_period": step_period(seq, dataset)})
    return pd.DataFrame(rows)


def frame_rate_table(root, avail: dict[str, list[str]]) -> pd.DataFrame:
    """Median step period per dataset and gait action, and for CMU the frame rate its files
    would need for H3.6M's walking cadence (the calibration)."""
    parts = [step_periods(root, d, a) for d, a in (("h36m", "walking"), ("cmu", "walking"),
                                                    ("cmu", "running")) if a in avail.get(d, [])]
    if not parts:
        return pd.DataFrame()
    files = pd.concat(parts, ignore_index=True).dropna(subset=["step_period"])
    table = files.groupby(["dataset", "action"], sort=False)["step_period"].agg(
        ["median", "min", "max", "count"]).reset_index()
    h36m = table[(table.dataset == "h36m") & (table.action == "walking")]["median"]
    if len(h36m):
        seconds = float(h36m.iloc[0]) / H36M_FPS  # one step at H3.6M's walking cadence
        table["implied_fps"] = np.where(table.action == "walking", table["median"] / seconds, np.nan)
        table["step_seconds_if_25fps"] = table["median"] / H36M_FPS
    return table
