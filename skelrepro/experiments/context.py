"""A regeneration's context, resolved once: data, profile, output folder, device.

Every notebook starts with ``ctx = context(profile, data_dir, out_dir, device, jobs)`` and
passes ``ctx`` on; nothing re-derives the data root, its identity or the evaluable actions.
Paths are recorded as the user gave them, relative to the repository (``../shared/data``),
so committed results and executed notebooks carry no machine's layout.

Without the data, a context reads the data's description from the results store
(experiments/reference.py): tables, figures and claims are computed from the store alone,
and a cell that needs the raw windows asks ``ctx.needs_data(...)`` and is skipped.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import pandas as pd

from skelrepro.data.io import DataError
from skelrepro.data.manifest import data_id
from skelrepro.data.synthetic import is_synthetic, synthetic_root_in, write_synthetic
from skelrepro.data.check import trainable_actions
from skelrepro.data.specs import CMU, H36M
from skelrepro.experiments.evaldata import available
from skelrepro.experiments.fill import fill
from skelrepro.experiments.plan import Job, Trained, jobs, table_runs
from skelrepro.experiments.records import store_for
from skelrepro.experiments.reference import DataCard, Reference, find_card, write_card
from skelrepro.experiments.results import Results
from skelrepro.experiments.profiles import Profile, get_profile
from skelrepro.reporting.provenance import REPO, display_path, provenance, repo_path
from skelrepro.reporting.tables import wide, write_table
from skelrepro.training.executors import DaskCluster, LocalPool
from skelrepro.training.runs import RunConfig, cache_root
from skelrepro.training.scheduler import set_threads


@dataclass(frozen=True)
class Context:
    profile: Profile
    root: Path | None  # the data folder, absolute (for reading); None: the store alone
    data_label: str  # the data folder as recorded ("../shared/data", or "synthetic")
    data_id: str
    synthetic: bool
    avail: dict[str, list[str]]  # evaluable actions per dataset
    trainable: dict[str, list[str]]  # actions with training files of their own, per dataset
    out_dir: Path
    device: str = "cpu"
    jobs: int = 2
    started: float = field(default_factory=time.time)

    @property
    def card(self) -> DataCard:
        return DataCard(self.data_id, self.data_label, self.synthetic, self.avail, self.trainable)

    @property
    def own(self) -> tuple[str, ...]:
        """Evaluable CMU actions with training files of their own (the CMU per-action runs)."""
        return tuple(a for a in self.avail.get("cmu", []) if a in self.trainable.get("cmu", []))

    def keep_card(self) -> None:
        """Write the data's description to the store (for readers without the data)."""
        if self.root is not None:
            write_card(store_for(self).folder, self.card)

    def needs_data(self, what: str) -> bool:
        """Whether the raw data is at hand for ``what`` (a cell's purpose: one that reads a
        model's predictions on the real windows); if not, say so in one line: the cell is
        skipped."""
        if self.root is None:
            print(f"skipped without the data: {what} reads the raw windows (run with --data)")
        return self.root is not None

    def raw_root(self, what: str) -> Path:
        """The data folder for ``what`` (a cell that reads the files themselves, no trained
        model): without one, the synthetic data instead (the datasets' layout, shapes and
        skeletons, made-up motion), said in one line."""
        if self.root is not None:
            return self.root
        print(f"without the data: {what} runs on the synthetic data instead (the same layout, "
              "shapes and skeletons, made-up motion; run with --data for the real files)")
        return write_synthetic(synthetic_root_in(cache_root()))

    def has(self, dataset: str, action: str | None = None) -> bool:
        acts = self.avail.get(dataset, [])
        return bool(acts) if action is None else action in acts

    def runs(self, table: str) -> list[RunConfig]:
        """The runs behind one of notebook 02's tables or figures (plan.table_runs)."""
        return table_runs(table, self.avail, self.profile, self.own)

    def jobs_for(self, *tables: str) -> list[Job]:
        return jobs(tables, self.avail, self.profile, self.own)

    def train(self, *tables: str, progress: bool = False,
              executor: LocalPool | DaskCluster | None = None) -> Trained:
        """Make sure the results store holds the record of every run ``tables`` need:
        train and evaluate the missing ones (experiments.fill, without a deadline), and say
        how many. Returns the jobs (their budgets are the ones the tables report).
        ``executor``: where the training runs (default: ``self.jobs`` local processes)."""
        report = fill(self, None, tables, executor=executor or LocalPool(self.jobs), progress=progress,
                      log=lambda msg: None)
        planned = self.jobs_for(*tables)
        runs = {r for job in planned for r in job.runs}
        print(f"{', '.join(tables)}: {len(runs)} runs, their records in the store "
              f"({len(report.recorded)} made now)", flush=True)
        return Trained(tuple(planned))

    @cached_property
    def results(self) -> Results:
        """The evaluations of this context's runs, read from its results store."""
        return Results(self)

    @cached_property
    def reference(self) -> Reference:
        """Zero-velocity's and the nearest neighbour's evaluations, from the store (made
        from the data where it lacks them)."""
        return Reference(self, store_for(self).folder)

    def provenance(self, table: str, **extra) -> dict:
        return provenance(self.profile.name, self.card, self.profile.seeds, self.started,
                          table=table, **extra)

    def publish(self, df: pd.DataFrame, name: str, title: str, footer: str = "",
                **extra) -> dict[str, pd.DataFrame]:
        """Write ``tables/<name>.{csv,md,provenance.json}`` and return the display views,
        {dataset: view} for every dataset present (the notebook shows them)."""
        write_table(df, name, self.out_dir, self.provenance(name, **extra), title=title,
                    footer=footer)
        return {d: wide(df, d) for d in dict.fromkeys(df["dataset"])}


def context(profile: str, data_dir: str | None | bool = None, out_dir: str | None = None,
            device: str = "cpu", jobs: int = 2) -> Context:
    """Resolve once: the data folder (``data_dir``; None: the generated synthetic data for a
    synthetic profile, the results store alone for a real one; False: the store alone), its
    identity and evaluable actions, and the output folder (``out_dir``, default results/
    for real data, build/smoke for synthetic). Writes nothing: the data's description goes
    to the store with the first record or reference file written there (keep_card)."""
    prof = get_profile(profile)
    set_threads(1)  # evaluation too: a table must not depend on the machine's core count
    out = repo_path(out_dir) if out_dir else REPO / ("build/smoke" if prof.synthetic else "results")
    if data_dir is False or (data_dir is None and not prof.synthetic):
        card = find_card(store_for(_bare(prof, out)).folder)
        return Context(prof, None, card.label, card.data_id, card.synthetic, card.avail, card.trainable,
                       out, device, jobs)
    if data_dir:
        root = repo_path(data_dir)
        if not root.is_dir():
            raise DataError(f"{display_path(root)}: data folder not found")
        label = display_path(data_dir)
    else:
        root, label = write_synthetic(synthetic_root_in(cache_root())), "synthetic"
    avail = available(root)
    if not any(avail.values()):
        raise DataError(f"{label}: no evaluable Human3.6M or CMU action found (expected "
                        f"{label}/h3.6m/dataset/S5/... or {label}/cmu_mocap/test/...)")
    trainable = {spec.name: trainable_actions(spec, root) for spec in (H36M, CMU) if spec.name in avail}
    return Context(prof, root.resolve(), label, data_id(root), is_synthetic(root), avail, trainable,
                   out, device, jobs)


def _bare(prof: Profile, out: Path) -> Context:
    """A context with no data, only to name the store's folder."""
    return Context(prof, None, "", "", False, {}, {}, out)
