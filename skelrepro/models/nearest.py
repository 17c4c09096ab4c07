"""Nearest-neighbour continuation: a model-free baseline (ours) that shows what the protocol
rewards.

For a test window, the last ``match`` observed frames (normalized) are compared with every
run of ``match`` consecutive frames in the action's training sequences; the continuations
of the ``k`` nearest are averaged as offsets from their own last matched frame and added to
the last observed frame (so the prediction starts where the observation ends, as every
trained model here does through its residual connection):

    x_hat(t) = x_last + (1/k) * sum_j [ y_j(t) - y_j(0) ]

``k`` and ``match`` are chosen per dataset and horizon on the validation sequences (one
training file per action held out, ``load(holdout=True)``: the library is then the other
training files), never on the test windows; the test rows then match against every
training file.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from skelrepro.data.dataset import MotionData
from skelrepro.eval.evaluation import Predictor, evaluate

GRID_K = (1, 2, 3, 5, 10, 20, 50, 100)
GRID_MATCH = (1, 2, 3, 5, 10, 20, 30, 50)


class TooFewCandidates(ValueError):
    """The library holds fewer candidate frames than the k nearest asked for."""


@dataclass(frozen=True)
class Choice:
    k: int
    match: int  # observed frames compared

    def label(self) -> str:
        return f"k = {self.k}, match {self.match} frame{'s' if self.match > 1 else ''}"


def library_ids(data: MotionData, action: str) -> list:
    """The training sequences an action is matched against: its own, or, for an action with
    no training file of its own (CMU washwindow in our copy), those of every loaded action."""
    return data.train_ids(action) or data.train_ids()


class Library:
    """``action``'s training sequences of ``data`` (library_ids; its validation sequences,
    if held out, are not in it) as one array of normalized frames."""

    def __init__(self, data: MotionData, action: str):
        self.seqs = [data.normalize(data.train[s]) for s in library_ids(data, action)]
        self.title = f"{data.spec.title} '{action}'"
        if not self.seqs:
            raise ValueError(f"{self.title}: no training sequence to match against")
        self.frames = np.concatenate(self.seqs).astype(np.float32)
        self.starts = np.cumsum([0] + [len(s) for s in self.seqs[:-1]])

    def ends(self, match: int, t_out: int) -> np.ndarray:
        """The last matched frame of every candidate: a full match behind it, t_out after."""
        return np.concatenate([s + np.arange(match - 1, len(q) - t_out) for s, q in zip(self.starts, self.seqs)])

    def check(self, candidates: int, k: int, t_out: int) -> None:
        if candidates < k:
            raise TooFewCandidates(f"{self.title}: {candidates} candidate frames for k = {k} at T = {t_out}")

    def continuation(self, observed: np.ndarray, near: np.ndarray, t_out: int) -> np.ndarray:
        """The last observed frame plus the mean motion after the (W, k) ``near`` ends."""
        after = self.frames[near[..., None] + np.arange(1, t_out + 1)]  # (W, k, T, D)
        offsets = (after - self.frames[near][:, :, None]).mean(axis=1)
        return observed[:, -1:].astype(np.float64) + offsets


def nearest_neighbour(data: MotionData, action: str, choice: Choice) -> Predictor:
    """The predictor over ``action``'s Library."""
    lib, m, keyed = Library(data, action), choice.match, {}

    def library(t_out: int):
        ends = lib.ends(m, t_out)
        lib.check(len(ends), choice.k, t_out)
        keys = np.concatenate([lib.frames[ends - m + 1 + j] for j in range(m)], axis=1)
        return ends, keys, (keys ** 2).sum(1)

    def predict(observed: np.ndarray, t_out: int) -> np.ndarray:
        if t_out not in keyed:
            keyed[t_out] = library(t_out)
        ends, keys, norms = keyed[t_out]
        query = observed[:, -m:].reshape(len(observed), -1).astype(np.float32)
        dist = norms[None] - 2 * query @ keys.T  # + |query|^2, the same for every candidate
        near = ends[np.argpartition(dist, choice.k - 1, axis=1)[:, :choice.k]]  # (W, k)
        return lib.continuation(observed, near, t_out)
    return predict


class GridNeighbours:
    """``nearest_neighbour`` for every (k, match) of the grid at once: the distances of one
    batch of windows to every library frame are computed once, frame by frame, and summed
    over the match lengths (the matched runs of frames nest), and the nearest max(k) are
    sorted once. ~60x less work than one predictor per grid point; the same neighbours
    up to ties and float rounding of the distances (the grid only ranks choices; the chosen
    one is then run by ``nearest_neighbour`` itself)."""

    def __init__(self, data: MotionData, action: str, ks: tuple[int, ...] = GRID_K,
                 matches: tuple[int, ...] = GRID_MATCH):
        self.ks, self.matches = ks, matches
        self.lib = Library(data, action)
        self._key, self._order = None, {}

    def _nearest(self, observed: np.ndarray, t_out: int) -> dict[int, np.ndarray]:
        """match -> (W, up to max(k)) candidate ends, nearest first."""
        key = (observed.tobytes(), t_out)
        if key != self._key:
            f = self.lib.frames
            norms, total, order = (f ** 2).sum(1), np.zeros((len(observed), len(f)), np.float32), {}
            for j in range(max(self.matches)):  # observed frame 49 - j against library frame e - j
                q = observed[:, -1 - j].astype(np.float32)
                d = norms[None] - 2 * q @ f.T + (q ** 2).sum(1)[:, None]
                if j < len(f):
                    total[:, j:] += d[:, : len(f) - j]
                if j + 1 in self.matches:
                    ends = self.lib.ends(j + 1, t_out)
                    dist = total[:, ends]
                    n = min(max(self.ks), len(ends))
                    if n == 0:
                        order[j + 1] = np.zeros((len(observed), 0), dtype=int)
                        continue
                    top = np.argpartition(dist, n - 1, axis=1)[:, :n]
                    rank = np.argsort(np.take_along_axis(dist, top, 1), axis=1, kind="stable")
                    order[j + 1] = ends[np.take_along_axis(top, rank, 1)]
            self._key, self._order = key, order
        return self._order

    def predictor(self, choice: Choice) -> Predictor:
        def predict(observed: np.ndarray, t_out: int) -> np.ndarray:
            order = self._nearest(observed, t_out)[choice.match]
            self.lib.check(order.shape[1], choice.k, t_out)
            return self.lib.continuation(observed, order[:, : choice.k], t_out)
        return predict


def validation_grid(datasets: dict[str, MotionData], t_out: int, metric: str,
                    ks: tuple[int, ...] = GRID_K, matches: tuple[int, ...] = GRID_MATCH) -> pd.DataFrame:
    """``metric`` on the validation windows for every (k, match) of the grid and every
    action; ``datasets``: action -> its data loaded with the validation files held out."""
    rows = []
    for action, data in datasets.items():
        grid = GridNeighbours(data, action, ks, matches)
        for k in ks:
            for match in matches:
                try:
                    ev = evaluate(data, action, "val", t_out, grid.predictor(Choice(k, match)))
                    value = ev.summary()[metric]
                except TooFewCandidates:  # a small library: this (k, match) is not a choice
                    value = np.nan
                rows.append(dict(action=action, k=k, match=match, value=value))
    return pd.DataFrame(rows)


def grid_means(grid: pd.DataFrame) -> pd.Series:
    """(k, match) -> the validation error averaged over the actions; NaN where some
    action's library cannot serve that k."""
    by = grid.groupby(["k", "match"])["value"]
    return by.mean().where(by.count() == grid["action"].nunique())


def choose(grid: pd.DataFrame) -> Choice:
    """The (k, match) with the lowest validation error averaged over the actions."""
    k, match = grid_means(grid).idxmin()
    return Choice(int(k), int(match))
