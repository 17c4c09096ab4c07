"""Where a table came from: commit, profile, data identity, seeds, wall time, machine."""
from __future__ import annotations

import os
import platform
import subprocess
import time
from pathlib import Path

import torch

from .data.manifest import data_id
from .data.synthetic import is_synthetic

REPO = Path(__file__).resolve().parent.parent


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True,
                              timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def provenance(profile: str, data_root: str | Path, seeds, started: float, **extra) -> dict:
    """``started``: time.time() when the table's work began."""
    dirty = _git("status", "--porcelain", "--untracked-files=no", "--", "skelrepro", "notebooks")
    root = Path(data_root)
    return {
        "commit": (_git("rev-parse", "--short=12", "HEAD") or "unknown") + ("+dirty" if dirty else ""),
        "profile": profile,
        "data": ("synthetic " if is_synthetic(root) else "") + data_id(root),
        "data_path": str(root.resolve()),
        "seeds": list(seeds),
        "wall_s": round(time.time() - started, 1),
        "machine": f"{platform.machine()} {os.cpu_count()} cpus, {platform.system()}",
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **extra,
    }
