"""What a profile's training costs: per job, its runs, the iterations still to train (what
the run cache already holds is subtracted) and the core-hours they take.

The estimate is measured speed times work. The speeds are data (``speeds.json`` beside
this module): ms per model-iteration of each family's own training step, one thread,
batch 16, at T = 10 and 25, written by ``python benchmarks/train_speed.py --save`` with
the machine it ran on. SkelNet variants scale with their parameter count (the stacked
step is bound by its matmuls); a run's iterations are those of the largest budget any of
its jobs reads it at, so a run shared by two tables is counted once in the total.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from skelrepro.experiments.plan import Job
from skelrepro.models.registry import get_family
from skelrepro.training.checkpoints import resume_iteration
from skelrepro.training.runs import RunConfig, snapshot_path

SPEEDS = Path(__file__).with_name("speeds.json")


@dataclass(frozen=True)
class Speeds:
    machine: dict
    measured: str
    ms: dict[str, dict[str, float]]  # family -> {horizon: ms per model-iteration}

    def of(self, run: RunConfig) -> float:
        """ms per iteration of ``run``, at the measured horizon nearest its own."""
        if run.family not in self.ms:
            raise ValueError(f"no measured speed for the {run.family} family in {SPEEDS.name}; "
                             "measure it: python benchmarks/train_speed.py --save")
        by_t = self.ms[run.family]
        ms = by_t[min(by_t, key=lambda t: abs(int(t) - run.t_out))]
        family = get_family(run.family)
        if family.speed_reference:  # measured on one variant: the others scale by size
            variant, dataset = family.speed_reference
            ms *= family.parameter_count(run.variant, run.dataset) / family.parameter_count(variant, dataset)
        return ms

    def assuming(self, families, ms: float = 0.0) -> "Speeds":
        """These speeds, with ``ms`` for each of ``families`` not measured: for a fill with no
        deadline, where no estimate decides anything."""
        return Speeds(self.machine, self.measured,
                      {**{f: {"10": ms} for f in families if f not in self.ms}, **self.ms})

    def label(self) -> str:
        m = self.machine
        return f"{m['cpu']}{' (AMX)' if m.get('amx') else ''}, {self.measured}"


def load_speeds(path: Path = SPEEDS) -> Speeds:
    try:
        raw = json.loads(Path(path).read_text())
        return Speeds(raw["machine"], raw["measured"], raw["ms_per_model_iteration"])
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f"{path}: no readable speeds ({exc}); measure them: "
                         "python benchmarks/train_speed.py --save") from None


def done_iterations(run: RunConfig, budget: int, data_id: str, cache: Path | None = None) -> int:
    """How far the cache has ``run`` towards ``budget``: all of it where the snapshot is
    there, else its resume checkpoint's iteration."""
    if snapshot_path(run, data_id, budget, cache).exists():
        return budget
    return min(resume_iteration(run, data_id, cache), budget)


def cost_table(jobs: list[Job], data_id: str, speeds: Speeds, cache: Path | None = None,
               held: set[RunConfig] | None = None) -> pd.DataFrame:
    """One row per job name (its families together), and a total over distinct runs:
    runs, iterations planned, iterations still to train, estimated core-hours. With
    ``held`` (the runs whose record the results store holds): those train nothing, and
    the rows count the records held and missing."""
    rows, need = [], {}
    by_table: dict[str, list[Job]] = {}
    for job in jobs:
        by_table.setdefault(job.table, []).append(job)
        for run in job.runs:
            need[run] = max(need.get(run, 0), job.iterations)
    for table, its in by_table.items():
        mine: dict[RunConfig, int] = {}
        for job in its:  # a run two jobs of one table share counts once, at the larger budget
            for run in job.runs:
                mine[run] = max(mine.get(run, 0), job.iterations)
        rows.append(_row(table, sorted({r.family for r in mine}), list(mine.items()), data_id, speeds,
                         cache, held))
    rows.append(_row("total (distinct runs)", sorted({r.family for r in need}), list(need.items()),
                     data_id, speeds, cache, held))
    return pd.DataFrame(rows)


def _row(table: str, families: list[str], work: list[tuple[RunConfig, int]], data_id: str,
         speeds: Speeds, cache: Path | None, held: set[RunConfig] | None = None) -> dict:
    left = [(run, 0 if held is not None and run in held else budget - done_iterations(run, budget, data_id, cache))
            for run, budget in work]
    row = {"table": table, "families": ", ".join(families), "runs": len(work)}
    if held is not None:
        n_held = sum(run in held for run, _ in work)
        row.update({"records held": n_held, "records missing": len(work) - n_held})
    measured = [(run, n) for run, n in left if run.family in speeds.ms]
    unmeasured = sorted({run.family for run, n in left if n and run.family not in speeds.ms})
    row.update({"iterations": sum(b for _, b in work), "to train": sum(n for _, n in left),
                "core-hours": round(sum(n * speeds.of(run) for run, n in measured) / 3.6e6, 2)})
    if unmeasured:
        row["note"] = f"speed not measured: {', '.join(unmeasured)}"
    return row


def scaled(speeds: Speeds, ratio: dict[str, float], label: str) -> Speeds:
    """``speeds`` with each family's times multiplied by ``ratio[family]`` (another device's
    time over this CPU's, measured side by side): the same estimate for that device."""
    ms = {f: {t: v * ratio.get(f, 1.0) for t, v in by_t.items()} for f, by_t in speeds.ms.items()}
    return Speeds({**speeds.machine, "cpu": label, "amx": False}, speeds.measured, ms)
