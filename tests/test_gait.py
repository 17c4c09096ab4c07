"""The frame-rate measurement: step periods from forward kinematics."""
import numpy as np
import pytest

from skelrepro.eval.gait import autocorrelation_period, frame_rate_table
from skelrepro.experiments.evaldata import available


@pytest.mark.parametrize("period", [9, 17, 33])
def test_autocorrelation_finds_the_period(period):
    t = np.arange(400)
    signal = np.sin(2 * np.pi * t / period) + 0.1 * np.random.default_rng(0).normal(size=t.size)
    assert autocorrelation_period(signal) == period
    assert autocorrelation_period(np.ones(50)) is None  # flat: no period


def test_cmu_files_play_faster_than_25_fps(real_root):
    """H3.6M walkers step every ~0.7 s at 25 fps; CMU's walking files need about twice as
    many frames per step, and at 25 fps their runners would step every ~0.9 s, which no
    runner does: the CMU files are not 25 fps."""
    table = frame_rate_table(real_root, available(real_root)).set_index(["dataset", "action"])
    h36m = table.loc[("h36m", "walking"), "median"]
    assert 14 <= h36m <= 21
    assert table.loc[("cmu", "walking"), "median"] >= 1.7 * h36m
    assert table.loc[("cmu", "walking"), "implied_fps"] > 40
    assert table.loc[("cmu", "running"), "step_seconds_if_25fps"] > 0.6
