"""A training run as data: its frozen configuration, its key, its cache folder, the seeds
of its random streams and the data it trains on.

A run's key hashes everything that determines its weights (dataset, action, horizon,
model variant, training hyperparameters, noise, seed) plus the identity of the data.
The iteration budget is *not* part of it: with a constant learning rate the model at
iteration 15,000 of a 30,000-iteration run is the 15,000-iteration model, so profiles
read different snapshots of the same run.
"""
from __future__ import annotations

import hashlib
import json
import os
import zlib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from skelrepro.data.dataset import STANDARD_RATE, MotionData, load
from skelrepro.data.specs import get_spec
from skelrepro.models.registry import get_family

POOLED = "all"  # action name of a model trained on every action of the dataset


@dataclass(frozen=True)
class TrainConfig:
    """What the loop reads of a run besides its model: the batch size. Every family's
    optimisation is its model config's (models/<family>.py)."""

    batch_size: int = 16


# Fields added after the cache was filled enter a run's key only when they differ from
# their default, so every existing run keeps its key (and its checkpoints).
KEYED_WHEN_SET = ("holdout", "train_rates", "family", "upstream")
# The key's "train" entry as every run's key has held it since the cache was first filled,
# whatever the family: SkelNet's optimisation, when it was the training layer's. It is the
# keys' format, not a setting: a config whose optimisation is keyed there (SkelNetConfig's
# KEYED_UNDER_TRAIN) writes its own values over it.
KEYED_TRAIN = {"lr": 0.01, "clip": 5.0, "l2": 0.001}


def _field_default(cls, name: str):
    return next(f.default for f in fields(cls) if f.name == name)


@dataclass(frozen=True)
class RunConfig:
    dataset: str  # h36m / cmu
    action: str  # an action, or "all" (one model on every action)
    t_out: int  # 25 long-term, 10 short-term
    variant: str = "skelnet"  # a name in the family's VARIANTS (models/<family>.py)
    stats: str = "per_action"  # normalization statistics: per_action / pooled
    noise_std: float = 0.0  # Gaussian input noise in normalized space (robustness study)
    holdout: bool = False  # train without the validation sequences (data.dataset.load)
    train_rates: tuple[int, ...] = (STANDARD_RATE,)  # row rates of the training files; (1, 2, 3): speed augmentation
    seed: int = 0
    train: TrainConfig = field(default_factory=TrainConfig)
    family: str = "skelnet"  # a name in models.registry.FAMILIES
    # this run's changes to its variant's configuration, (field, value) pairs of the
    # family's config (the CMU study's learning rates and L2 weight); keyed through it
    changes: tuple[tuple[str, object], ...] = ()
    # the frozen models this run reads (the Merging network: SkelNet's and the C-RNN's
    # snapshots); their configurations and iterations enter this run's key
    upstream: tuple["Upstream", ...] = ()

    def __post_init__(self) -> None:
        # one spelling per set of rates, so equal runs share a key (and a hashable field)
        object.__setattr__(self, "train_rates", tuple(sorted(set(self.train_rates))))
        object.__setattr__(self, "changes", tuple(sorted(dict(self.changes).items())))

    @property
    def model(self):
        """The model configuration: the family's named variant (models/<family>.py), with
        this run's ``changes``."""
        config = get_family(self.family).config(self.variant)
        if not self.changes:
            return config
        unknown = [name for name, _ in self.changes if name not in {f.name for f in fields(config)}]
        if unknown:
            raise ValueError(f"{self.family} variant {self.variant!r}: its config has no field "
                             f"{', '.join(map(repr, unknown))} (models/{self.family}.py)")
        return replace(config, **dict(self.changes))

    def describe(self) -> dict:
        model = asdict(self.model)
        for name in type(self.model).KEYED_WHEN_SET:  # the same rule for a model config's fields
            if model[name] == _field_default(type(self.model), name):
                del model[name]
        train = {**asdict(self.train), **KEYED_TRAIN}
        for name in type(self.model).KEYED_UNDER_TRAIN:
            train[name] = model.pop(name)
        # the run's own family's version (models/family.py): a change to one trainer
        # moves only that family's keys; an upstream run carries its own
        out = {**asdict(self), "model": model, "train": train,
               "code_version": get_family(self.family).code_version}
        del out["changes"]  # keyed through the model (and "train") they change
        defaults = {f.name: f.default for f in fields(RunConfig) if f.name in KEYED_WHEN_SET}
        for name, default in defaults.items():
            if out[name] == default:
                del out[name]
        if self.upstream:
            out["upstream"] = [{"run": u.run.describe(), "iteration": u.iteration}
                               for u in self.upstream]
        return out

    def key(self, data_id: str) -> str:
        blob = json.dumps({"run": self.describe(), "data": data_id}, sort_keys=True)
        return hashlib.sha1(blob.encode()).hexdigest()[:16]

    def label(self) -> str:
        noise = f" noise {self.noise_std}" if self.noise_std else ""
        holdout = " (validation held out)" if self.holdout else ""
        rates = f" rates {self.train_rates}" if self.train_rates != (STANDARD_RATE,) else ""
        changed = dict(self.changes)
        train = "".join(f" {f.name} {changed[f.name]}" for f in fields(self.model) if f.name in changed)
        stats = " pooled stats" if self.stats == "pooled" and self.action != POOLED else ""
        on = (" on " + " + ".join(f"{u.run.variant}@{u.iteration}" for u in self.upstream)
              if self.upstream else "")
        return (f"{self.variant} {self.dataset}/{self.action} T={self.t_out} "
                f"seed {self.seed}{noise}{rates}{train}{stats}{holdout}{on}")


@dataclass(frozen=True)
class Upstream:
    """A frozen model another run reads: a run, and the snapshot of it that is read."""

    run: RunConfig
    iteration: int


def cache_root() -> Path:
    """Where checkpoints live: $SKELREPRO_CACHE, else ~/.cache/skelrepro (never in git)."""
    return Path(os.environ.get("SKELREPRO_CACHE", Path.home() / ".cache" / "skelrepro"))


def run_dir(run: RunConfig, data_id: str, cache: Path | None = None) -> Path:
    return (cache or cache_root()) / "runs" / run.key(data_id)


def snapshot_path(run: RunConfig, data_id: str, iteration: int, cache: Path | None = None) -> Path:
    return run_dir(run, data_id, cache) / f"it{iteration:06d}.pt"


def run_seed(run: RunConfig, data_id: str, stream: int) -> int:
    """The seed of one of a run's random streams, by number (its family's ``streams`` name
    them: models/family.py)."""
    return zlib.crc32(f"{run.key(data_id)}/{stream}".encode())


def load_for_run(run: RunConfig, root: str | Path) -> MotionData:
    """The data a run trains on: its action (or all actions) with its statistics, less the
    validation sequences where the run holds them out."""
    spec = get_spec(run.dataset)
    actions = spec.actions if run.action == POOLED else (run.action,)
    stats = "pooled" if run.action == POOLED else run.stats
    # training needs no test file
    return load(spec, root, actions, stats, require_test=False, holdout=run.holdout,
                train_rates=run.train_rates)
