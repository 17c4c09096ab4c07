"""A regeneration's context, resolved once: data, profile, output folder, device.

Every notebook starts with ``ctx = context(profile, data_dir, out_dir, device, jobs)`` and
passes ``ctx`` on; nothing re-derives the data root, its identity or the evaluable actions.
Paths are recorded as the user gave them, relative to the repository (``../shared/data``),
so committed results and executed notebooks carry no machine's layout.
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
from skelrepro.experiments.evaldata import available, cmu_per_action_actions
from skelrepro.experiments.fill import fill
from skelrepro.experiments.plan import Job, Trained, jobs, table_runs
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
    root: Path  # the data folder, absolute (for reading)
    data_label: str  # the data folder as recorded ("../shared/data", or "synthetic")
    data_id: str
    synthetic: bool
    avail: dict[str, list[str]]  # evaluable actions per dataset
    out_dir: Path
    device: str = "cpu"
    jobs: int = 2
    started: float = field(default_factory=time.time)

    def has(self, dataset: str, action: str | None = None) -> bool:
        acts = self.avail.get(dataset, [])
        return bool(acts) if action is None else action in acts

    def runs(self, table: str) -> list[RunConfig]:
        """The runs behind one of notebook 02's tables or figures (plan.table_runs)."""
        return table_runs(table, self.avail, self.profile, cmu_per_action_actions(self.root, self.avail))

    def jobs_for(self, *tables: str) -> list[Job]:
        return jobs(tables, self.avail, self.profile, cmu_per_action_actions(self.root, self.avail))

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

    def provenance(self, table: str, **extra) -> dict:
        return provenance(self.profile.name, self.root, self.profile.seeds, self.started,
                          table=table, **extra)

    def publish(self, df: pd.DataFrame, name: str, title: str, footer: str = "",
                **extra) -> dict[str, pd.DataFrame]:
        """Write ``tables/<name>.{csv,md,provenance.json}`` and return the display views,
        {dataset: view} for every dataset present (the notebook shows them)."""
        write_table(df, name, self.out_dir, self.provenance(name, **extra), title=title,
                    footer=footer)
        return {d: wide(df, d) for d in dict.fromkeys(df["dataset"])}


def context(profile: str, data_dir: str | None = None, out_dir: str | None = None,
            device: str = "cpu", jobs: int = 2) -> Context:
    """Resolve once: the data folder (``data_dir``, or the generated synthetic data for a
    synthetic profile), its identity and evaluable actions, and the output folder
    (``out_dir``, default results/ for real data, build/smoke for synthetic)."""
    prof = get_profile(profile)
    set_threads(1)  # evaluation too: a table must not depend on the machine's core count
    if data_dir:
        root = repo_path(data_dir)
        if not root.is_dir():
            raise DataError(f"{display_path(root)}: data folder not found")
        label = display_path(data_dir)
    elif prof.synthetic:
        root, label = write_synthetic(synthetic_root_in(cache_root())), "synthetic"
    else:
        raise DataError(f"profile {profile!r} runs on real data: pass --data PATH "
                        "(a folder holding h3.6m/dataset and/or cmu_mocap)")
    avail = available(root)
    if not any(avail.values()):
        raise DataError(f"{label}: no evaluable Human3.6M or CMU action found (expected "
                        f"{label}/h3.6m/dataset/S5/... or {label}/cmu_mocap/test/...)")
    out = repo_path(out_dir) if out_dir else REPO / ("build/smoke" if prof.synthetic else "results")
    return Context(prof, root.resolve(), label, data_id(root), is_synthetic(root), avail,
                   out, device, jobs)
