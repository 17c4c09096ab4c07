"""A small synthetic dataset in the real layouts, so every notebook runs with no download.

Each action moves some body parts strongly (legs cycling for "walking", the right arm for
"eating", ...) and every other used dim a little, so the models have structure to learn
and the per-part metric has something to show. Exactly the standard used dims vary
(54 for H3.6M, 70 for CMU); every other column is exactly 0, as in the real files.
Deterministic from the seed; a MANIFEST.tsv is written like the real data's. Files are
gzip-compressed like ours, except the CMU test files, so both readers are exercised.
"""
from __future__ import annotations

import gzip
import io
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from skelrepro.data.manifest import MANIFEST, git_blob_sha1
from skelrepro.data.parts import get_partition
from skelrepro.data.specs import CMU, H36M, DatasetSpec

FPS = 50
VERSION = 3  # bump when the generated data change

# action -> {part: (amplitude in rad, frequency in Hz)}; unlisted parts jitter only.
H36M_MOTION = {
    "walking": {"right_leg": (0.6, 1.0), "left_leg": (0.6, 1.0), "left_arm": (0.2, 1.0),
                "right_arm": (0.2, 1.0)},
    "eating": {"right_arm": (0.5, 0.5), "torso": (0.1, 0.25)},
    "smoking": {"left_arm": (0.45, 0.3), "torso": (0.08, 0.2)},
    "discussion": {"left_arm": (0.3, 0.8), "right_arm": (0.3, 0.7), "torso": (0.15, 0.4)},
}
CMU_MOTION = {
    "walking": {"left_leg": (0.6, 1.0), "right_leg": (0.6, 1.0), "left_arm": (0.2, 1.0)},
    "running": {"left_leg": (0.9, 1.8), "right_leg": (0.9, 1.8), "right_arm": (0.4, 1.8)},
    "soccer": {"right_leg": (0.7, 0.6), "left_arm": (0.3, 0.6), "torso": (0.1, 0.3)},
    "basketball": {"left_arm": (0.6, 1.2), "right_arm": (0.6, 1.2), "torso": (0.15, 0.6)},
}


def _sequence(spec: DatasetSpec, motion: dict, rng: np.random.RandomState, n: int) -> np.ndarray:
    used = np.asarray(spec.used_dims)
    part = get_partition(spec.name, "five")
    frames = np.zeros((n, spec.n_cols))
    t = np.arange(n) / FPS
    speed = rng.uniform(0.85, 1.15)  # subject / take variation
    base = rng.normal(0.0, 0.2, len(used))
    amp = np.full(len(used), 0.03)
    freq = np.full(len(used), 0.2)
    for name, idx in zip(part.names, part.groups):
        if name in motion:
            a, f = motion[name]
            amp[list(idx)] = a * rng.uniform(0.7, 1.0, len(idx))
            freq[list(idx)] = f
    amp[:6] = 0.03  # the global dims (root translation, rotation) only jitter
    # One phase per part, dims of a part a quarter cycle apart: the pose then tells where
    # in its cycle each part is, so the next pose is predictable from the current one.
    phase = np.zeros(len(used))
    for idx in part.groups:
        phase[list(idx)] = rng.uniform(0, 2 * np.pi) + np.arange(len(idx)) * np.pi / 2
    drift = np.cumsum(rng.normal(0, 0.0005, (n, len(used))), axis=0)
    values = base + amp * np.sin(2 * np.pi * freq * speed * t[:, None] + phase) + drift
    values[:, :3] *= 100.0  # root translation in millimetre-like units
    frames[:, used] = values
    return frames


def _encode(frames: np.ndarray) -> bytes:
    buf = io.StringIO()
    np.savetxt(buf, frames, fmt="%.7f", delimiter=",")
    return buf.getvalue().encode("ascii")


def write_synthetic(path: str | Path, seed: int = 0, frames: tuple[int, int] = (360, 460)) -> Path:
    """Write ``path/h3.6m/dataset`` (.txt.gz) and ``path/cmu_mocap`` (.txt) plus a manifest.

    Built in a temporary folder and moved into place, so a failure leaves nothing behind.
    Returns ``path``. An existing complete folder of the same seed and version is reused.
    """
    path = Path(path)
    stamp = f"synthetic seed={seed} version={VERSION}"
    if (path / "SYNTHETIC").is_file() and (path / "SYNTHETIC").read_text() == stamp:
        return path
    rng = np.random.RandomState(seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".synthetic-", dir=path.parent))
    rows = ["path\tgit_blob_sha1\tbytes_uncompressed\tlines"]
    try:
        for spec, motion, compress in ((H36M, H36M_MOTION, True), (CMU, CMU_MOTION, False)):
            folder = tmp / spec.subdir
            for action in motion:
                for seq in spec.train_ids(action) + spec.test_ids(action):
                    data = _encode(_sequence(spec, motion[action], rng, rng.randint(*frames)))
                    stem = spec.stem(folder, seq)
                    stem.parent.mkdir(parents=True, exist_ok=True)
                    rel = f"{stem.relative_to(tmp)}.txt"
                    lines = data.count(b"\n")
                    rows.append(f"{rel}\t{git_blob_sha1(data)}\t{len(data)}\t{lines}")
                    if compress or seq[0] != "test":  # CMU test files stay plain .txt
                        (tmp / (rel + ".gz")).write_bytes(gzip.compress(data, compresslevel=1, mtime=0))
                    else:
                        (tmp / rel).write_bytes(data)
        (tmp / MANIFEST).write_text("\n".join(rows) + "\n")
        (tmp / "SYNTHETIC").write_text(stamp)
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


def is_synthetic(root: str | Path) -> bool:
    """True for a folder written by :func:`write_synthetic` (published numbers do not apply)."""
    return (Path(root) / "SYNTHETIC").is_file()


def synthetic_root_in(cache: Path) -> Path:
    """Where the embedded dataset is generated inside a cache folder (one per VERSION)."""
    return Path(cache) / f"synthetic-v{VERSION}"
