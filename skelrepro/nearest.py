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

from .data.dataset import MotionData
from .evaluation import Predictor, evaluate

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


def nearest_neighbour(data: MotionData, action: str, choice: Choice) -> Predictor:
    """The predictor over ``action``'s training sequences of ``data`` (library_ids; its
    validation sequences, if held out, are not in the library)."""
    seqs = [data.normalize(data.train[s]) for s in library_ids(data, action)]
    if not seqs:
        raise ValueError(f"{data.spec.title} '{action}': no training sequence to match against")
    frames = np.concatenate(seqs).astype(np.float32)
    starts = np.cumsum([0] + [len(s) for s in seqs[:-1]])
    m, libraries = choice.match, {}

    def library(t_out: int):
        # the last matched frame of every candidate: a full match behind it, t_out frames after
        ends = np.concatenate([s + np.arange(m - 1, len(q) - t_out) for s, q in zip(starts, seqs)])
        if len(ends) < choice.k:
            raise TooFewCandidates(f"{data.spec.title} '{action}': {len(ends)} candidate frames for "
                             f"k = {choice.k} at T = {t_out}")
        keys = np.concatenate([frames[ends - m + 1 + j] for j in range(m)], axis=1)
        return ends, keys, (keys ** 2).sum(1)

    def predict(observed: np.ndarray, t_out: int) -> np.ndarray:
        if t_out not in libraries:
            libraries[t_out] = library(t_out)
        ends, keys, norms = libraries[t_out]
        query = observed[:, -m:].reshape(len(observed), -1).astype(np.float32)
        dist = norms[None] - 2 * query @ keys.T  # + |query|^2, the same for every candidate
        near = ends[np.argpartition(dist, choice.k - 1, axis=1)[:, :choice.k]]  # (W, k)
        after = frames[near[..., None] + np.arange(1, t_out + 1)]  # (W, k, T, D)
        offsets = (after - frames[near][:, :, None]).mean(axis=1)
        return observed[:, -1:].astype(np.float64) + offsets
    return predict


def validation_grid(datasets: dict[str, MotionData], t_out: int, metric: str) -> pd.DataFrame:
    """``metric`` on the validation windows for every (k, match) of the grid and every
    action; ``datasets``: action -> its data loaded with the validation files held out."""
    rows = []
    for action, data in datasets.items():
        for k in GRID_K:
            for match in GRID_MATCH:
                try:
                    ev = evaluate(data, action, "val", t_out, nearest_neighbour(data, action, Choice(k, match)))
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
