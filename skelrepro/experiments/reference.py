"""What the data alone gives, kept in the results store beside the runs' records.

Every table sets its models beside zero-velocity, and some beside the nearest neighbour;
neither trains. Their evaluations, the windows every model was scored on, the nearest
neighbour's validation grid and the data's description (its id and evaluable actions) are
computed from the data once, written under ``<store>/reference/<data id>/``, and read back
from there, so a reader with the repository and no data sees the same tables:

- ``data.npz``: the data's description (what ``context()`` needs without the data);
- ``<dataset>-<action>.npz``: per-window, per-frame errors of zero-velocity and the nearest
  neighbour (float16, as the runs' records) and the window starts, one array per protocol,
  horizon, input noise and normalization regime asked for;
- ``<dataset>-tables.npz``: small tables of the data (the nearest neighbour's validation
  grid per horizon, the CMU validation split).

A file is a record (store/record.py): written atomically, read only when its checksum holds.
Without the data, an evaluation that was never written is an error that names the file and
the command that writes it.
"""
from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from skelrepro.data.parts import get_partition
from skelrepro.eval.evaluation import evaluate
from skelrepro.eval.metrics import euler_part_errors
from skelrepro.eval.protocol import windows_for
from skelrepro.experiments.evaldata import eval_data
from skelrepro.experiments.records import ERROR_DTYPE
from skelrepro.experiments.results import StoredEvaluation, StoredWindows
from skelrepro.models.nearest import Choice, nearest_neighbour
from skelrepro.models.zero_velocity import zero_velocity
from skelrepro.store.record import Record, StoreError, read_record, write_record
from skelrepro.training.runs import POOLED, RunConfig

VERSION = 1  # of what a reference file holds; a reader refuses another
ZERO_VELOCITY, NEAREST = "zero-velocity", "nearest neighbour"
CARD = "data"
REWRITE = "delete it and run the notebook with --data to write it again"
NEEDS_DATA = ("needs the data: run this notebook with --data (or data_dir) pointing at the "
              "folder that holds h3.6m/dataset and/or cmu_mocap")


@dataclass(frozen=True)
class DataCard:
    """The data a store's records were made from, as far as a context needs it."""

    data_id: str
    label: str  # the folder as recorded ("../shared/data", or "synthetic")
    synthetic: bool
    avail: dict[str, list[str]]  # evaluable actions per dataset
    trainable: dict[str, list[str]]  # actions with training files of their own, per dataset

    def to_json(self) -> str:
        # datasets stay in their order (every table lists them so)
        return json.dumps(dict(data_id=self.data_id, label=self.label, synthetic=self.synthetic,
                               avail=self.avail, trainable=self.trainable))

    @classmethod
    def from_json(cls, text: str) -> "DataCard":
        d = json.loads(text)
        return cls(d["data_id"], d["label"], bool(d["synthetic"]),
                   {k: list(v) for k, v in d["avail"].items()},
                   {k: list(v) for k, v in d["trainable"].items()})


def reference_root(store_folder: Path) -> Path:
    return Path(store_folder) / "reference"


def write_card(store_folder: Path, card: DataCard) -> Path:
    """``card`` as ``reference/<data id>/data.npz`` (rewritten only when it changes)."""
    path = reference_root(store_folder) / card.data_id / f"{CARD}.npz"
    if path.is_file():
        try:
            if read_card(path).to_json() == card.to_json():
                return path
        except StoreError:
            pass  # damaged: written again below
    rec = Record({"key": f"reference/{card.data_id}/{CARD}", "version": VERSION, "data_id": card.data_id})
    rec.add(np.array(card.to_json()), kind="card")
    return write_record(path, rec)


def read_card(path: Path) -> DataCard:
    rec = _read(path, f"reference/{path.parent.name}/{CARD}")
    return DataCard.from_json(str(rec.get(kind="card")))


def find_card(store_folder: Path) -> DataCard:
    """The one data description a store holds (a context without the data reads it)."""
    cards = sorted(reference_root(store_folder).glob(f"*/{CARD}.npz"))
    if len(cards) != 1:
        found = ", ".join(p.parent.name for p in cards) or "none"
        raise StoreError(f"{reference_root(store_folder)}: a context without the data reads the "
                         f"store's one data description, and it holds {found}; {NEEDS_DATA}")
    return read_card(cards[0])


def _read(path: Path, key: str) -> Record:
    rec = read_record(path, key, fix=REWRITE)
    if rec.meta.get("version") != VERSION:
        raise StoreError(f"{path}: a reference file of version {rec.meta.get('version')}, not {VERSION}; {REWRITE}")
    return rec


class Reference:
    """Zero-velocity's and the nearest neighbour's evaluations, the window starts and the
    small tables of the data for one context: read from the store, computed from the data
    (and written) where the store lacks them and the data is at hand."""

    def __init__(self, ctx, store_folder: Path):
        self.ctx = ctx
        self.folder = reference_root(store_folder) / ctx.data_id
        self._files: dict[str, Record] = {}

    # -- evaluations ---------------------------------------------------------------------
    def zero_velocity(self, dataset: str, action: str, protocol: str, t_out: int,
                      noise: float = 0.0, pooled: bool | None = None, holdout: bool = False,
                      parts: bool = False) -> StoredEvaluation:
        """Zero-velocity on ``action``'s windows of ``protocol`` (a test protocol, or the
        training / held-out windows), inputs with noise of std ``noise``, the data
        normalized as eval_data does (``pooled``, ``holdout``); ``parts``: each body
        part's per-frame error too (Figure 2)."""
        return self._evaluation(ZERO_VELOCITY, None, dataset, action, protocol, t_out, noise, pooled,
                                holdout, parts)

    def zero_velocity_for(self, run: RunConfig, action: str, protocol: str, t_out: int | None = None,
                          noise: float = 0.0) -> StoredEvaluation:
        """Zero-velocity on the data as ``run`` was trained with it (its statistics)."""
        return self.zero_velocity(run.dataset, action, protocol, t_out or run.t_out, noise,
                                  pooled=run.action == POOLED or run.stats == "pooled", holdout=run.holdout)

    def nearest(self, dataset: str, action: str, protocol: str, t_out: int, choice: Choice,
                noise: float = 0.0) -> StoredEvaluation:
        """The nearest neighbour with ``choice`` (its library clean, its query with noise)."""
        return self._evaluation(NEAREST, choice, dataset, action, protocol, t_out, noise, None, False, False)

    def starts(self, dataset: str, action: str, protocol: str, t_out: int, holdout: bool) -> np.ndarray:
        """The start of every window of ``protocol`` (what pairing checks compare)."""
        where = dict(kind="starts", protocol=protocol, t_out=t_out, holdout=holdout)
        name = f"{dataset}-{action}"
        found = self._file(name).find(**where)
        if not found:
            self.zero_velocity(dataset, action, protocol, t_out, pooled=None, holdout=holdout)
            found = self._file(name).find(**where)
        return self._file(name).arrays[found[0]["array"]]

    def _evaluation(self, method: str, choice: Choice | None, dataset: str, action: str, protocol: str,
                    t_out: int, noise: float, pooled: bool | None, holdout: bool,
                    parts: bool) -> StoredEvaluation:
        pooled = dataset == "cmu" if pooled is None else bool(pooled)
        name = f"{dataset}-{action}"
        where = dict(kind="errors", method=method, protocol=protocol, t_out=t_out, noise=float(noise),
                     pooled=pooled, holdout=bool(holdout),
                     k=choice.k if choice else None, match=choice.match if choice else None)
        partition = get_partition(dataset, "five")
        rec = self._file(name)
        if not rec.find(part="complete", **where) or parts and not rec.find(part=partition.names[0], **where):
            data = self._data(name, dataset, action, pooled, holdout)
            predict = zero_velocity if method == ZERO_VELOCITY else nearest_neighbour(data, action, choice)
            ev = evaluate(data, action, protocol, t_out, predict, noise)
            if not rec.find(part="complete", **where):
                rec.add(ev.errors.astype(ERROR_DTYPE), windows=len(ev.windows), part="complete", **where)
            if parts:
                dims = [partition.metric_dims(g) for g in range(len(partition.names))]
                for part, errs in zip(partition.names, euler_part_errors(ev.pred, ev.target, data.spec.euler,
                                                                         ev.observed, dims)):
                    rec.add(errs.astype(ERROR_DTYPE), windows=len(ev.windows), part=part, **where)
            at = dict(kind="starts", protocol=protocol, t_out=t_out, holdout=bool(holdout))
            if not rec.find(**at):
                rec.add(ev.windows.starts.astype(np.int64), **at)
            self._write(name)
        errors = rec.get(part="complete", **where).astype(np.float64)
        by_part = ({p: rec.get(part=p, **where).astype(np.float64) for p in partition.names} if parts else {})
        data = None if self.ctx.root is None else eval_data(dataset, self.ctx.root, action, pooled, holdout)
        starts = self.starts(dataset, action, protocol, t_out, bool(holdout))
        windows = StoredWindows(protocol, action, t_out, len(errors), starts)
        if data is not None:  # the windows themselves (their frames, for the animations)
            windows = windows_for(data, action, protocol, t_out)
        remake = None
        if data is not None and method == ZERO_VELOCITY:  # its forecast, for the animations
            remake = lambda: evaluate(data, action, protocol, t_out, zero_velocity, noise).pred  # noqa: E731
        return StoredEvaluation(errors, windows, parts=by_part, data=data, remake=remake)

    # -- small tables of the data ------------------------------------------------------
    def frame(self, dataset: str, what: str, compute, **where) -> pd.DataFrame:
        """A small table computed from ``dataset``'s files alone (the nearest neighbour's
        validation grid, the CMU split), named ``what`` and ``where``: ``compute()`` makes
        it where the store lacks it."""
        name = f"{dataset}-tables"
        rec = self._file(name)
        where = dict(kind="frame", what=what, **where)
        if not rec.find(**where):
            if self.ctx.root is None:
                raise self._missing(name, f"{what} of {dataset} ({where})")
            rec.add(np.array(compute().to_json(orient="table", index=False)), **where)
            self._write(name)
        df = pd.read_json(io.StringIO(str(rec.get(**where))), orient="table")
        return df.astype({c: object for c in df.columns if pd.api.types.is_string_dtype(df[c])})

    # -- files ---------------------------------------------------------------------------
    def path(self, name: str) -> Path:
        return self.folder / f"{name}.npz"

    def _file(self, name: str) -> Record:
        if name not in self._files:
            path = self.path(name)
            self._files[name] = (_read(path, self._key(name)) if path.is_file() else
                                 Record({"key": self._key(name), "version": VERSION, "data_id": self.ctx.data_id}))
        return self._files[name]

    def _key(self, name: str) -> str:
        return f"reference/{self.ctx.data_id}/{name}"

    def _data(self, name: str, dataset: str, action: str, pooled: bool, holdout: bool):
        if self.ctx.root is None:
            raise self._missing(name, f"this evaluation of {dataset}/{action}")
        return eval_data(dataset, self.ctx.root, action, pooled, holdout)

    def _missing(self, name: str, what: str) -> StoreError:
        return StoreError(f"{self.path(name)}: {what} was never written to the store; {NEEDS_DATA}")

    def _write(self, name: str) -> None:
        """Write one file, keeping what another process wrote to it meanwhile."""
        rec, path = self._files[name], self.path(name)
        if path.is_file():
            theirs = _read(path, self._key(name))
            for entry in theirs.meta.get("index", []):
                where = {k: v for k, v in entry.items() if k not in ("array", "windows")}
                if not rec.find(**where):
                    rec.add(theirs.arrays[entry["array"]], **{k: v for k, v in entry.items() if k != "array"})
        write_record(path, rec)
        self.ctx.keep_card()
