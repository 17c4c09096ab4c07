"""A run's files in the cache, and the one skeleton both training loops save and resume
through: config.json, the resume checkpoint, the snapshots and the training log, each
written atomically (a killed job never leaves half a file), each verified when read, and
the lock that keeps two processes from training one run.

A damaged file is never read as if it were whole. A damaged resume checkpoint is set aside
(``checkpoint.pt.damaged``) and the run starts over: training is deterministic, so it ends
with the same weights. A damaged snapshot is refused by name, with the fix.
"""
from __future__ import annotations

import csv
import json
import os
import pickle
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

import torch

try:
    import fcntl
except ImportError:  # Windows: no advisory locks; run one ``train`` at a time there
    fcntl = None

from skelrepro.data.io import DataError
from skelrepro.training.runs import RunConfig, run_dir, snapshot_path

LOG_EVERY = 100  # iterations between two rows of a run's log
CHECKPOINT_KEYS = ("iteration", "state", "log")  # what every resume checkpoint holds


class DamagedFile(DataError):
    """A file of the run cache that cannot be read back whole."""


def checkpoint_path(run: RunConfig, data_id: str, cache: Path | None = None) -> Path:
    """A run's own resume point (weights, optimizer state, its random streams, its log)."""
    return run_dir(run, data_id, cache) / "checkpoint.pt"


def load_checked(path: Path, what: str, run: RunConfig, required: tuple[str, ...] = ("state",),
                 map_location: str | None = None, weights_only: bool = False) -> dict:
    """``torch.load`` of a cache file that says which file and which run when it fails
    (a checkpoint holds numpy random states, so only a snapshot loads ``weights_only``)."""
    try:
        obj = torch.load(path, map_location=map_location, weights_only=weights_only)
    except torch.cuda.OutOfMemoryError:
        raise  # the file is whole: the device is full
    except (EOFError, RuntimeError, ValueError, pickle.UnpicklingError) as exc:
        # empty, truncated or not a torch file (an OSError is the filesystem's, not the file's)
        raise DamagedFile(_damaged(path, what, run, f"{type(exc).__name__}: {exc}".splitlines()[0])) from None
    missing = [k for k in required if not isinstance(obj, dict) or k not in obj]
    if missing:
        raise DamagedFile(_damaged(path, what, run, f"no {', '.join(missing)} in it"))
    return obj


def _damaged(path: Path, what: str, run: RunConfig, why: str) -> str:
    return (f"{path}: damaged {what} of {run.label()} ({why}); delete the run folder "
            f"{path.parent} and train again (python -m skelrepro train ...): a run retrains "
            "to the same weights")


def resume_iteration(run: RunConfig, data_id: str, cache: Path | None = None) -> int:
    """The iteration ``run`` resumes from: its checkpoint's, or 0 (none, or a damaged one)."""
    path = checkpoint_path(run, data_id, cache)
    if not path.exists():
        return 0
    try:
        return int(load_checked(path, "checkpoint", run, CHECKPOINT_KEYS, map_location="cpu")["iteration"])
    except DamagedFile:
        return 0


def atomic_save(obj, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def write_log(log: list[dict], path: Path) -> None:
    """log.csv: one row per logged iteration (every column any row has; blank where a row
    lacks one, e.g. rows logged before a term was)."""
    tmp = path.with_suffix(".tmp")
    fields = list(dict.fromkeys(k for row in log for k in row)) or ["iteration", "loss"]
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(log)
    os.replace(tmp, path)


def write_config(run: RunConfig, data_id: str, cache: Path | None = None) -> None:
    """config.json: the run's key, data and full configuration, for a reader of the cache.
    Derived from the run, so a damaged or stale one is simply written anew."""
    rdir = run_dir(run, data_id, cache)
    rdir.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"key": run.key(data_id), "data_id": data_id, **run.describe()}, indent=2)
    tmp = rdir / "config.json.tmp"
    tmp.write_text(text)
    os.replace(tmp, rdir / "config.json")


def log_due(done: int) -> bool:
    """Whether iteration ``done`` writes a row of the training log."""
    return done % LOG_EVERY == 0 or done == 1


class RunFiles:
    """One run's files while it trains: where it resumes from, which snapshots and
    checkpoints are due after an iteration, and its log. The loop drives it: ``resume()``
    once, then ``after(done, ...)`` each iteration and ``log_row()`` when ``log_due(done)``."""

    def __init__(self, run: RunConfig, data_id: str, cache: Path, iterations: int,
                 snapshots: tuple[int, ...] = (), checkpoint_every: int = 1000):
        self.run, self.data_id, self.cache = run, data_id, cache
        self.iterations = iterations
        self.snapshots = set(snapshots) | {iterations}
        self.checkpoint_every = checkpoint_every
        self.checkpoint = checkpoint_path(run, data_id, cache)
        self.log: list[dict] = []

    def resume(self) -> dict | None:
        """The checkpoint to resume from (its log restored), or None to start from scratch.
        Writes config.json. A damaged checkpoint is set aside and the run starts over."""
        state = None
        if self.checkpoint.exists():
            try:
                state = load_checked(self.checkpoint, "checkpoint", self.run, CHECKPOINT_KEYS,
                                     map_location="cpu")
            except DamagedFile as exc:
                aside = self.checkpoint.with_name("checkpoint.pt.damaged")
                os.replace(self.checkpoint, aside)
                print(f"{exc.args[0].split(';')[0]}; set aside as {aside.name}, training "
                      "again from the start (same weights at the end)", file=sys.stderr, flush=True)
        if state is not None:
            self.log = list(state["log"])
        write_config(self.run, self.data_id, self.cache)
        return state

    def log_row(self, done: int, row: dict) -> None:
        self.log.append({"iteration": done, **row})

    def after(self, done: int, weights: Callable[[], dict], checkpoint: Callable[[], dict],
              timed: bool = False) -> bool:
        """After iteration ``done``: the snapshot (``weights()``) and the checkpoint
        (``checkpoint()``: the loop's resume state) that are due; ``timed``: the loop's
        clock says one is due. Returns whether a checkpoint was written."""
        if done in self.snapshots:
            atomic_save({"state": weights(), "iteration": done, "config": self.run.describe()},
                        snapshot_path(self.run, self.data_id, done, self.cache))
            write_log(self.log, run_dir(self.run, self.data_id, self.cache) / "log.csv")
        if done % self.checkpoint_every == 0 or done == self.iterations or timed:
            atomic_save({"iteration": done, **checkpoint(), "log": self.log}, self.checkpoint)
            return True
        return False


def load_snapshot_state(run: RunConfig, data_id: str, iteration: int, cache: Path | None = None,
                        map_location: str | None = None) -> dict:
    """The weights of ``run``'s snapshot at ``iteration``, verified (refused by name)."""
    path = snapshot_path(run, data_id, iteration, cache)
    if not path.is_file():
        raise DataError(f"{path}: no snapshot of {run.label()} at iteration {iteration}; "
                        "train it first (python -m skelrepro train ...)")
    return load_checked(path, f"snapshot (iteration {iteration})", run, map_location=map_location,
                        weights_only=True)["state"]


@contextmanager
def run_lock(run: RunConfig, data_id: str, cache: Path | None = None, wait: bool = False,
             name: str = "train.lock"):
    """Hold a run's lock while training it; yields whether this process got it (``wait``
    blocks until it does). The OS drops the lock when its holder exits, killed or not, so
    no stale lock outlives a crash, and two ``train`` processes can share one cache.
    ``name``: another lock of the run (the store's fill holds ``record.lock`` while it
    trains and evaluates a run, around the training's own lock)."""
    path = run_dir(run, data_id, cache) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        if fcntl is not None:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                yield False
                return
        yield True  # closing the file releases the lock
