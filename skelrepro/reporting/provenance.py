"""Where a table came from: commit, trainer version, profile (and its seeds), data identity, wall
time, machine."""
from __future__ import annotations

import os
import platform
import subprocess
import time
from pathlib import Path

import torch

from skelrepro.models.registry import FAMILIES

REPO = Path(__file__).resolve().parents[2]


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True,
                              timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def repo_path(path: str | Path) -> Path:
    """A path as given: absolute stays, relative is relative to the repository root."""
    path = Path(path).expanduser()
    return path if path.is_absolute() else REPO / path


def display_path(path: str | Path) -> str:
    """How a path is recorded: relative to the repository where possible, so results
    carry no machine's layout."""
    path = Path(path)
    if not path.is_absolute():
        return path.as_posix()
    try:
        return Path(os.path.relpath(path.resolve(), REPO)).as_posix()
    except ValueError:  # another drive
        return path.as_posix()


def dirty_sources() -> list[str] | None:
    """The library and notebook files that differ from the commit (what a table made now
    could not be regenerated from); None where git cannot tell."""
    try:
        out = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                              "skelrepro", "notebooks"], cwd=REPO, capture_output=True, text=True,
                             timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return [line[3:] for line in out.splitlines() if line.strip()]


def machine() -> str:
    return f"{platform.machine()} {os.cpu_count()} cpus, {platform.system()}"


def commit() -> str:
    return _git("rev-parse", "--short=12", "HEAD") or "unknown"


def provenance(profile: str, data, seeds, started: float, **extra) -> dict:
    """``data``: the data's description (experiments.reference.DataCard: its id, its folder
    as recorded, whether it is synthetic); ``started``: time.time() when the table's work
    began."""
    return {
        "commit": commit(),
        "dirty": None if (dirty := dirty_sources()) is None else bool(dirty),
        # each family's training code version (models/family.py): a table made by an older
        # trainer cannot be regenerated to the same numbers
        "code_versions": {name: f.code_version for name, f in sorted(FAMILIES.items())},
        "profile": profile,
        "data": ("synthetic " if data.synthetic else "") + data.data_id,
        "data_path": "synthetic" if data.synthetic else data.label,
        # the profile's seeds, not the table's: each row's note says which seeds it reads
        "profile_seeds": list(seeds),
        "wall_s": round(time.time() - started, 1),
        "machine": machine(),
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **extra,
    }
