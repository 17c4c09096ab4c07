"""The nearest-neighbour baseline: exact on its own training frames, continues from the last
observed frame, and its (k, match) choice ignores what a small library cannot serve."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from skelrepro.models.nearest import (GRID_K, GRID_MATCH, Choice, GridNeighbours, TooFewCandidates,
                                      choose, nearest_neighbour)


def _data(seqs: dict) -> SimpleNamespace:
    """The part of MotionData the baseline reads (identity normalization)."""
    return SimpleNamespace(spec=SimpleNamespace(title="toy"), train=seqs,
                           normalize=lambda x: np.asarray(x, dtype=np.float64),
                           train_ids=lambda action=None: [k for k in seqs if action is None or k[1] == action])


def _walk(n: int, seed: int) -> np.ndarray:
    return np.cumsum(np.random.default_rng(seed).normal(size=(n, 3)), axis=0)


def test_a_window_cut_from_training_continues_as_the_training_sequence():
    seq = _walk(200, 0)
    predict = nearest_neighbour(_data({(1, "a"): seq}), "a", Choice(k=1, match=3))
    observed = np.stack([seq[40:90], seq[100:150]])
    pred = predict(observed, 10)
    np.testing.assert_allclose(pred[0], seq[90:100], atol=1e-4)
    np.testing.assert_allclose(pred[1], seq[150:160], atol=1e-4)


def test_the_continuation_is_an_offset_added_to_the_last_observed_frame():
    seq = _walk(200, 1)
    predict = nearest_neighbour(_data({(1, "a"): seq}), "a", Choice(k=1, match=1))
    shifted = seq[None, 40:90] + 0.001  # nearest to frame 89 itself, but not equal to it
    np.testing.assert_allclose(predict(shifted, 5)[0], seq[90:95] + 0.001, atol=1e-4)


def test_k_nearest_average_and_other_actions_are_not_matched():
    a = _walk(100, 2)
    decoy = a + 0.0101  # "b": nearer to the query than either copy of "a", another future
    decoy[60:] += 5.0
    data = _data({(1, "a"): a, (2, "a"): a + 0.02, (1, "b"): decoy})
    predict = nearest_neighbour(data, "a", Choice(k=2, match=1))
    observed = a[None, 10:60] + 0.01  # halfway between the two copies of the same motion
    np.testing.assert_allclose(predict(observed, 4)[0], a[60:64] + 0.01, atol=1e-4)
    # matched against "b", the same query would continue 5 away
    decoy_only = nearest_neighbour(_data({(1, "b"): decoy}), "b", Choice(k=1, match=1))
    assert np.abs(decoy_only(observed, 4)[0] - a[60:64]).min() > 4


def test_too_few_candidates_and_the_choice_skips_them():
    predict = nearest_neighbour(_data({(1, "a"): _walk(20, 4)}), "a", Choice(k=50, match=5))
    with pytest.raises(TooFewCandidates, match="toy 'a': 6 candidate frames for k = 50 at T = 10"):
        predict(np.zeros((1, 50, 3)), 10)
    grid = pd.DataFrame([dict(action="a", k=1, match=1, value=1.0), dict(action="b", k=1, match=1, value=3.0),
                         dict(action="a", k=5, match=1, value=0.5), dict(action="b", k=5, match=1, value=np.nan),
                         dict(action="a", k=2, match=2, value=1.5), dict(action="b", k=2, match=2, value=2.0)])
    assert choose(grid) == Choice(k=2, match=2)  # (5, 1) is best on "a" but cannot serve "b"


def test_the_grid_finds_the_same_neighbours_as_one_predictor_per_point():
    rng = np.random.default_rng(5)
    data = _data({(1, "a"): _walk(400, 6), (2, "a"): _walk(300, 7), (1, "b"): _walk(300, 8)})
    observed = rng.normal(size=(4, 50, 3)).cumsum(axis=1)
    grid = GridNeighbours(data, "a")
    for k in GRID_K:
        for match in GRID_MATCH:
            expected = nearest_neighbour(data, "a", Choice(k, match))(observed, 10)
            np.testing.assert_allclose(grid.predictor(Choice(k, match))(observed, 10), expected, atol=1e-4)
    with pytest.raises(TooFewCandidates, match="toy 'a'"):
        GridNeighbours(_data({(1, "a"): _walk(20, 4)}), "a").predictor(Choice(50, 5))(observed, 10)
