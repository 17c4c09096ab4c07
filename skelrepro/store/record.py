"""One run's evaluations as a file of the results store: what every table, figure and claim
reads from that run, so that nothing downstream needs its weights.

A record is one ``.npz`` (numpy alone opens it, ``allow_pickle=False``):

- ``meta``: a JSON string: the run (its key, description, family and that family's code
  version, data id, profile, seed, iterations, wall seconds, machine, commit), the index
  of its arrays (one entry per array: what was evaluated) and the ``sha256`` of the arrays;
- ``a0``, ``a1``, ...: the arrays the index names: per-window, per-frame Euler errors
  (W, T), srnn8 predictions (W, T, C), the training log's columns.

A record is written atomically (a temporary file, then a rename), and read only after its
checksum matches: a cut or altered file is refused in one line that names it and the fix.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

FORMAT = 1  # the layout above; a reader refuses any other
REBUILD = ("delete it and run `python -m skelrepro train --profile {profile} --data DATA "
           "--hours H` to evaluate the run again")


class StoreError(ValueError):
    """A record that cannot be read back whole, or that is not the record asked for."""


def digest(arrays: dict[str, np.ndarray]) -> str:
    """sha256 over every array's name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass
class Record:
    """``meta`` (JSON-able) and ``arrays`` (name -> array); ``meta["index"]`` describes each
    array: ``kind`` (errors / prediction / log), and for an evaluation its ``iteration``,
    ``protocol``, ``t_out``, ``action``, ``noise``, ``predictor`` and ``part``."""

    meta: dict
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def key(self) -> str:
        return self.meta["key"]

    @property
    def index(self) -> pd.DataFrame:
        return pd.DataFrame(self.meta["index"])

    def add(self, array: np.ndarray, **entry) -> None:
        name = f"a{len(self.arrays)}"
        self.arrays[name] = np.asarray(array)
        self.meta.setdefault("index", []).append({"array": name, **entry})

    def find(self, **where) -> list[dict]:
        """Index entries matching every ``where`` field."""
        return [e for e in self.meta.get("index", []) if all(e.get(k) == v for k, v in where.items())]

    def get(self, **where) -> np.ndarray:
        """The one array matching ``where``; a clear error when none or several do."""
        found = self.find(**where)
        if len(found) != 1:
            have = sorted({(e.get("kind"), e.get("iteration"), e.get("protocol"), e.get("t_out"))
                           for e in self.meta.get("index", [])}, key=str)
            raise KeyError(f"record {self.key}: {len(found)} arrays match {where} (it holds "
                           f"kind/iteration/protocol/t_out {have})")
        return self.arrays[found[0]["array"]]

    def errors(self, iteration: int, protocol: str, action: str, t_out: int | None = None,
               predictor: str = "model", part: str = "complete") -> np.ndarray:
        """(W, T) Euler errors, float64, of one evaluation."""
        where = dict(kind="errors", iteration=iteration, protocol=protocol, action=action,
                     predictor=predictor, part=part)
        if t_out is not None:
            where["t_out"] = t_out
        return self.get(**where).astype(np.float64)

    def log(self) -> pd.DataFrame:
        """The training log (one row per logged iteration), as the run cache's log.csv."""
        cols = {e["column"]: self.arrays[e["array"]] for e in self.find(kind="log")}
        return pd.DataFrame(cols)


def write_record(path: str | Path, record: Record) -> Path:
    """Write ``record`` to ``path`` atomically, its checksum in its meta."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {**record.meta, "format": FORMAT, "sha256": digest(record.arrays)}
    payload = {"meta": np.array(json.dumps(meta, sort_keys=True)), **record.arrays}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".npz.tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    record.meta = meta
    return path


def read_record(path: str | Path, key: str | None = None, fix: str | None = None) -> Record:
    """The record at ``path``, checked whole (and, with ``key``, that it is that run's).
    ``fix``: what the refusal tells the reader to do (default: train the run again)."""
    path = Path(path)
    profile = path.parent.name or "PROFILE"
    fix = fix or REBUILD.format(profile=profile)
    if not path.is_file():
        raise StoreError(f"{path}: no such record; run `python -m skelrepro train --profile "
                         f"{profile} --data DATA --hours H` to train and evaluate its run")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
        meta = json.loads(str(arrays.pop("meta")))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
        raise StoreError(f"{path}: damaged record ({reason}); {fix}") from None
    except Exception as exc:  # whatever a cut zip member raises, the file is named
        reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
        raise StoreError(f"{path}: damaged record ({reason}); {fix}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise StoreError(f"{path}: not a format-{FORMAT} record; {fix}")
    if meta.get("sha256") != digest(arrays):
        raise StoreError(f"{path}: damaged record (its arrays do not match the checksum "
                         f"written with them); {fix}")
    if key is not None and meta.get("key") != key:
        raise StoreError(f"{path}: holds run {meta.get('key')!r}, not {key!r}; {fix}")
    return Record(meta, arrays)


@dataclass(frozen=True)
class Store:
    """A folder of records for one profile: ``<root>/<profile>/<run key>.npz``."""

    root: Path
    profile: str

    @property
    def folder(self) -> Path:
        return Path(self.root) / self.profile

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def has(self, key: str) -> bool:
        return self.path(key).is_file()

    def read(self, key: str) -> Record:
        return read_record(self.path(key), key)

    def write(self, record: Record) -> Path:
        return write_record(self.path(record.key), record)

    def trained_to(self, keys: list[str] | None = None) -> dict[str, int]:
        """key -> the iteration each record's run was evaluated up to (of ``keys``, default
        every record), from its meta alone: for scheduling; a file that cannot say is left
        out, so it is made again."""
        out = {}
        for key in self.keys() if keys is None else [k for k in keys if self.has(k)]:
            try:
                with np.load(self.path(key), allow_pickle=False) as z:
                    meta = json.loads(str(z["meta"]))
                out[key] = int(meta.get("trained_to", max(meta.get("iterations") or [-1])))
            except Exception:  # damaged: not held
                continue
        return out

    def keys(self) -> list[str]:
        return sorted(p.stem for p in self.folder.glob("*.npz")) if self.folder.is_dir() else []

    def size(self) -> int:
        """Bytes on disk of every record."""
        return sum(self.path(k).stat().st_size for k in self.keys())
