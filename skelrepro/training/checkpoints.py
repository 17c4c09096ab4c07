"""A run's files in the cache besides its snapshots: config.json, the resume checkpoint and
the training log, each written atomically (a killed job never leaves half a file), and the
lock that keeps two processes from training one run."""
from __future__ import annotations

import csv
import json
import os
from contextlib import contextmanager
from pathlib import Path

import torch

try:
    import fcntl
except ImportError:  # Windows: no advisory locks; run one ``train`` at a time there
    fcntl = None

from skelrepro.training.runs import RunConfig, run_dir

LOG_EVERY = 100  # iterations between two rows of a run's log


def checkpoint_path(run: RunConfig, data_id: str, cache: Path | None = None) -> Path:
    """A run's own resume point (weights, optimizer state, its random streams, its log)."""
    return run_dir(run, data_id, cache) / "checkpoint.pt"


def resume_iteration(run: RunConfig, data_id: str, cache: Path | None = None) -> int:
    path = checkpoint_path(run, data_id, cache)
    return int(torch.load(path, weights_only=False)["iteration"]) if path.exists() else 0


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
    """config.json: the run's key, data and full configuration (for a reader of the cache)."""
    rdir = run_dir(run, data_id, cache)
    rdir.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"key": run.key(data_id), "data_id": data_id, **run.describe()}, indent=2)
    (rdir / "config.json").write_text(text)


@contextmanager
def run_lock(run: RunConfig, data_id: str, cache: Path | None = None, wait: bool = False):
    """Hold a run's lock while training it; yields whether this process got it (``wait``
    blocks until it does). The OS drops the lock when its holder exits, killed or not, so
    no stale lock outlives a crash, and two ``train`` processes can share one cache."""
    path = run_dir(run, data_id, cache) / "train.lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        if fcntl is not None:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                yield False
                return
        yield True  # closing the file releases the lock
