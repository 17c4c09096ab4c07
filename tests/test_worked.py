"""Notebook 01's by-hand error: the steps of eval/worked.py, summed joint by joint as the
notebook sums them, give the library's vectorized error, frame by frame, on both datasets."""
from __future__ import annotations

import math

import numpy as np
import pytest

from skelrepro.eval import worked
from skelrepro.eval.evaluation import evaluate
from skelrepro.experiments.evaldata import available, eval_data
from skelrepro.models.zero_velocity import zero_velocity


def by_hand(target, pred, observed, spec, frame) -> float:
    truth = np.stack([worked.to_euler(f, spec) for f in target])
    guess = worked.to_euler(pred[frame], spec, prediction=True)
    seen = np.stack([worked.to_euler(f, spec) for f in observed]) if spec.std_over_window else None
    kept = worked.scored(truth, seen)
    total = 0.0
    for j in range(0, len(kept), 3):
        total += float((((truth[frame, j:j + 3] - guess[j:j + 3]) ** 2) * kept[j:j + 3]).sum())
    return math.sqrt(total)


@pytest.mark.parametrize("dataset", ["h36m", "cmu"])
def test_the_error_summed_by_hand_is_the_librarys(synthetic_root, dataset):
    action = available(synthetic_root)[dataset][0]
    data = eval_data(dataset, synthetic_root, action)
    ev = evaluate(data, action, "srnn8", 25, zero_velocity)

    def turned(observed, t_out):  # the held pose with one used dim moved: not zero-velocity
        out = zero_velocity(observed, t_out)
        out[..., 20] += 0.3
        return out
    moved = evaluate(data, action, "srnn8", 25, turned)
    for e in (ev, moved):
        for window, frame in ((0, 0), (0, 9), (3, 24)):
            mine = by_hand(e.target[window], e.pred[window], e.observed[window], data.spec.euler, frame)
            assert mine == pytest.approx(e.errors[window, frame], rel=1e-9, abs=1e-12)
    assert not np.allclose(moved.errors, ev.errors)  # the moved dim is scored
