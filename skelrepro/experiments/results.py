"""A run's evaluations read from its record in the results store, in the shape the tables
already read (``summary()``, ``curve()``, ``errors``, ``windows``, ``part_curves()``), so a
table computed from records and one computed from weights are the same function.

A missing record is an error that names it and the command that makes it; nothing here
loads weights or trains.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable
from functools import lru_cache

import numpy as np

from skelrepro.data.parts import Partition
from skelrepro.eval.metrics import summarize
from skelrepro.eval.protocol import SOURCE_LEN, window_frames, windows_for
from skelrepro.experiments.evaldata import run_actions, run_eval_data
from skelrepro.experiments.records import MODEL, store_for
from skelrepro.store.record import Record, StoreError
from skelrepro.training.runs import RunConfig


@dataclass
class StoredEvaluation:
    """One evaluation of a record: per-window, per-frame errors and what else it keeps."""

    errors: np.ndarray  # (W, T) float64
    windows: object  # eval.protocol.Windows (from the data) or StoredWindows
    parts: dict[str, np.ndarray] = field(default_factory=dict)  # part -> (W, T) (srnn8)
    part_mof: dict[str, np.ndarray] = field(default_factory=dict)  # part -> (W,)
    kept: np.ndarray | None = None  # (W, T, C) raw predictions, where the record keeps them
    data: object = None  # the MotionData the windows come from, where it is at hand
    remake: Callable[[], np.ndarray] | None = None  # the predictions made again (a method that trains nothing)

    @property
    def pred(self) -> np.ndarray | None:
        """(W, T, C) raw predictions: kept in the record, or made again from the data."""
        if self.kept is None and self.remake is not None:
            self.kept = self.remake()
        return self.kept

    @property
    def observed(self) -> np.ndarray:
        """(W, 50, C) raw observed frames (clean), from the data."""
        return self._frames()[0]

    @property
    def target(self) -> np.ndarray:
        """(W, T, C) raw ground truth, from the data."""
        return self._frames()[1]

    def _frames(self) -> tuple[np.ndarray, np.ndarray]:
        if self.data is None:
            raise StoreError("the observed frames and the ground truth are the data's: this "
                             "cell needs the data folder (--data)")
        norm = self.data.normalize(window_frames(self.data, self.windows))
        return self.data.unnormalize(norm[:, :SOURCE_LEN]), self.data.unnormalize(norm[:, SOURCE_LEN:])

    def summary(self) -> dict[str, float]:
        return summarize(self.errors)

    def curve(self) -> np.ndarray:
        return self.errors.mean(axis=0)

    def part_curves(self, partition: Partition) -> dict[str, np.ndarray]:
        """Per-frame error of each body part (and 'complete'), as Evaluation.part_curves."""
        missing = [p for p in partition.names if p not in self.parts]
        if missing:
            raise KeyError(f"the record keeps no per-frame error of {', '.join(missing)} here "
                           f"({self.windows.protocol}); per-window part means: part_means()")
        return {"complete": self.curve(), **{p: self.parts[p].mean(axis=0) for p in partition.names}}

    def part_means(self) -> dict[str, float]:
        """Each body part's mean error over windows and frames (and 'complete')."""
        return {"complete": float(self.errors.mean()), **{p: float(v.mean()) for p, v in self.part_mof.items()}}


@dataclass(frozen=True)
class StoredWindows:
    """The windows of a stored evaluation where the data is not at hand: their count."""

    protocol: str
    action: str
    t_out: int
    n: int
    starts: np.ndarray | None = None

    def __len__(self) -> int:
        return self.n


class Results:
    """The evaluations of ``ctx``'s runs, read from its store (records read once each)."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.store = store_for(ctx)
        self._records: dict[str, tuple[tuple, Record]] = {}  # key -> (file stamp, record)

    def record(self, run: RunConfig) -> Record:
        """The run's record, read again when its file changed (a later fill grows it)."""
        key = run.key(self.ctx.data_id)
        path = self.store.path(key)
        if not path.is_file():
            raise StoreError(
                f"{path}: no record of {run.label()}; make it with `python -m "
                f"skelrepro train --profile {self.ctx.profile.name} --data DATA --hours H`")
        stamp = (path.stat().st_mtime_ns, path.stat().st_size)
        if key not in self._records or self._records[key][0] != stamp:
            self._records[key] = (stamp, self.store.read(key))
        return self._records[key][1]

    def evaluation(self, run: RunConfig, iteration: int, protocol: str, action: str,
                   t_out: int | None = None, predictor: str = MODEL) -> StoredEvaluation:
        rec = self.record(run)
        t_out = t_out or run.t_out
        where = dict(iteration=iteration, protocol=protocol, action=action, t_out=t_out, predictor=predictor)
        errors = rec.errors(**where)
        parts = {e["part"]: rec.arrays[e["array"]].astype(np.float64)
                 for e in rec.find(kind="errors", **where) if e["part"] != "complete"}
        mof = {e["part"]: rec.arrays[e["array"]].astype(np.float64) for e in rec.find(kind="part_mof", **where)}
        preds = rec.find(kind="prediction", **where)
        data = run_eval_data(run, self.ctx.root, action) if self.ctx.root is not None else None
        return StoredEvaluation(errors, self._windows(run, action, protocol, t_out, len(errors)), parts, mof,
                                rec.arrays[preds[0]["array"]].astype(np.float64) if preds else None, data)

    def weights(self, run: RunConfig, iteration: int) -> np.ndarray:
        """The merging weights (w_s, w_t) of a Merging run's snapshot."""
        return self.record(run).get(kind="weights", iteration=iteration).astype(np.float64)

    def log(self, run: RunConfig):
        """The run's training log (its record keeps the run cache's log.csv)."""
        return self.record(run).log()

    def iterations(self, run: RunConfig, protocol: str) -> list[int]:
        """The iterations the record holds an evaluation on ``protocol`` at."""
        return sorted({e["iteration"] for e in self.record(run).find(kind="errors", protocol=protocol)})

    def evaluations(self, runs: list[RunConfig], iteration: int, protocol: str) -> dict:
        """(run, action) -> StoredEvaluation on ``protocol`` at each run's horizon: what
        evaldata.evaluate_runs computes from weights."""
        return {(run, action): self.evaluation(run, iteration, protocol, action)
                for run in runs for action in run_actions(run, self.ctx.avail)}

    def _windows(self, run: RunConfig, action: str, protocol: str, t_out: int, n: int):
        """The windows themselves where the data is at hand, else their starts from the
        store's reference files (pairing checks compare them)."""
        if self.ctx.root is None:
            starts = self.ctx.reference.starts(run.dataset, action, protocol, t_out, run.holdout)
            if len(starts) != n:
                raise StoreError(f"{self.store.path(run.key(self.ctx.data_id))}: {n} windows of {action} "
                                 f"({protocol}) stored, the store's reference gives {len(starts)}")
            return StoredWindows(protocol, action, t_out, n, starts)
        windows = _windows(run, str(self.ctx.root), action, protocol, t_out)
        if len(windows) != n:
            raise StoreError(f"{self.store.path(run.key(self.ctx.data_id))}: {n} windows of {action} "
                             f"({protocol}) stored, the data gives {len(windows)}")
        return windows


@lru_cache(maxsize=4096)
def _windows(run: RunConfig, root: str, action: str, protocol: str, t_out: int):
    return windows_for(run_eval_data(run, root, action), action, protocol, t_out)
