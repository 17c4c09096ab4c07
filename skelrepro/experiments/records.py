"""What the results store holds for each run of a profile, and how a record is made.

A run's record holds every evaluation any notebook reads from that run, so the notebooks
read records instead of weights. The plan says which iterations are read (every job's
budget and its kept snapshots); the rule below says what is evaluated at each:

- every test protocol of the profile, on every action the run is scored on, at the run's
  horizon, with its own input noise (the robustness study tests as it trains);
  CSS, a 25-frame model, at both horizons (its short-term rows read its first 10 frames);
- a run trained with validation held out: its training and held-out windows too (curves);
- SkelNet's long-term full model and its "w/o branches" ablation: the error of each body
  part too (Figure 2, the branch gains);
- a run that merges two upstream models: the mean of their forecasts too (Table 6's "w/o M");
- the srnn8 predictions of the runs whose tables export or animate them, at the budget;
- the merging weights, where a model has them (Table 5), and the training log.

Errors are stored per window and per frame, so every bootstrap and interval recomputes.
"""
from __future__ import annotations

import dataclasses
import platform
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

from skelrepro.data.dataset import STANDARD_RATE
from skelrepro.data.parts import get_partition
from skelrepro.eval.evaluation import evaluate
from skelrepro.eval.metrics import euler_part_errors
from skelrepro.eval.protocol import TRAINING, VALIDATION
from skelrepro.experiments.evaldata import run_eval_data
from skelrepro.experiments.plan import LONG, SHORT, jobs, tables
from skelrepro.models.registry import get_family
from skelrepro.reporting.provenance import commit
from skelrepro.store.record import Record, Store
from skelrepro.training.checkpoints import load_snapshot_state
from skelrepro.training.runs import POOLED, RunConfig, run_dir
from skelrepro.training.snapshots import load_snapshot, predictor

# Errors are computed in float64 and stored as float16 (relative precision 2^-11, so within
# 0.0005 rad of 1 rad): what keeps the cpu profile's store within 25 MB. A table's average
# over 8 windows and 10 frames or more moves by about 1e-4 at most; docs/store.md says so.
ERROR_DTYPE = np.float16
MODEL, UPSTREAM_MEAN = "model", "upstream mean"  # the predictors a record evaluates


# The jobs whose kept snapshots are read on every test protocol: notebook 05's convergence
# table, notebook 07's test diagnostic (at the snapshot validation picks). Other snapshots
# are read on srnn8 (notebook 02's test-set-selection diagnostic, of the first seed) and on
# the training and held-out windows of a run that holds validation out (the curves).
TEST_SNAPSHOT_JOBS = ("table3", "table3_budget", "cmu_gap")
SELECTION_JOBS = ("skelnet",)  # snapshots read on srnn8, first seed only


@dataclass(frozen=True)
class Contents:
    """What one run's record holds: at each iteration read, the protocols scored there."""

    run: RunConfig
    readings: tuple[tuple[int, tuple[str, ...]], ...]  # (iteration, protocols), ascending
    budgets: tuple[int, ...]  # the iterations a table reports (part errors there)
    exported: int | None  # the iteration whose srnn8 predictions are kept (the family's budget)
    tables: tuple[str, ...]  # the jobs that read it
    horizons: tuple[int, ...]
    actions: tuple[str, ...]
    parts: bool

    @property
    def iterations(self) -> tuple[int, ...]:
        return tuple(it for it, _ in self.readings)

    @property
    def last(self) -> int:
        return self.iterations[-1]

    def up_to(self, iteration: int) -> "Contents":
        """The readings at ``iteration`` and before (what a run trained that far can give)."""
        return dataclasses.replace(
            self, readings=tuple((it, ps) for it, ps in self.readings if it <= iteration),
            budgets=tuple(b for b in self.budgets if b <= iteration),
            exported=self.exported if self.exported is not None and self.exported <= iteration else None)


def _horizons(run: RunConfig) -> tuple[int, ...]:
    """A model of a fixed horizon (CSS) gives every table horizon up to it."""
    fixed = get_family(run.family).fixed_horizon
    return tuple(h for h in (SHORT, LONG) if h <= fixed) if fixed else (run.t_out,)


def _exports(run: RunConfig, first_seed: int) -> bool:
    """Whether the run keeps its srnn8 predictions: its family's plain (first) variant, clean
    (no noise, no held-out files, the standard rate, the official optimisation), first seed:
    Tables 1 and 2 export them, notebooks 04 and 08 animate them."""
    family = get_family(run.family)
    clean = (not run.noise_std and not run.holdout and run.train_rates == (STANDARD_RATE,)
             and not run.changes)
    return (family.exports and clean and run.variant == next(iter(family.variants))
            and run.seed == first_seed)


def plan_contents(ctx) -> dict[RunConfig, Contents]:
    """run -> the contents of its record, for every run the plan trains under ``ctx``."""
    first = ctx.profile.seeds[0]
    reads: dict[RunConfig, dict[int, set]] = {}
    budgets: dict[RunConfig, set] = {}
    readers: dict[RunConfig, list] = {}
    for job in jobs(tables(), ctx.avail, ctx.profile, ctx.own):
        for run in job.runs:
            baseline = get_family(run.family).baseline
            tests = tuple((ctx.profile.baseline_protocols if baseline else ()) or ctx.profile.protocols)
            splits = (TRAINING, VALIDATION) if run.holdout else ()
            at = reads.setdefault(run, {})
            at.setdefault(job.iterations, set()).update(tests + splits)
            for snap in job.snapshots:
                if job.table in TEST_SNAPSHOT_JOBS:
                    at.setdefault(snap, set()).update(tests + splits)
                elif job.table in SELECTION_JOBS and run.seed == first:
                    at.setdefault(snap, set()).update(("srnn8",) + splits)
                elif splits:
                    at.setdefault(snap, set()).update(splits)
            budgets.setdefault(run, set()).add(job.iterations)
            if job.table not in readers.setdefault(run, []):
                readers[run].append(job.table)
    order = {p: i for i, p in enumerate((*ctx.profile.protocols, "srnn8", "win256", TRAINING, VALIDATION))}
    out = {}
    for run, at in reads.items():
        actions = tuple(ctx.avail.get(run.dataset, [])) if run.action == POOLED else (run.action,)
        readings = tuple((it, tuple(sorted(ps, key=order.get))) for it, ps in sorted(at.items()))
        out[run] = Contents(
            run=run, readings=readings, budgets=tuple(sorted(budgets[run])),
            exported=ctx.profile.budget(run.family) if _exports(run, first) else None,
            tables=tuple(readers[run]), horizons=_horizons(run), actions=actions,
            parts=run.variant in get_family(run.family).part_variants and run.t_out == LONG)
    return out


def contents_for(ctx, tables: tuple[str, ...]) -> dict[RunConfig, Contents]:
    """The records ``tables`` need: for each run they train, what every table of the plan
    reads from it, up to the largest budget these tables read it at. A record made for a
    study at 2,000 iterations does not train its run on to the headline's 15,000; a fill
    that needs more makes the record again, further (the run resumes from its checkpoint)."""
    target: dict[RunConfig, int] = {}
    for job in jobs(tables, ctx.avail, ctx.profile, ctx.own):
        for run in job.runs:
            target[run] = max(target.get(run, 0), job.iterations)
    full = plan_contents(ctx)
    return {run: full[run].up_to(it) for run, it in target.items()}


def first_frames(predict, t_model: int):
    """``predict`` rolling out ``t_model`` frames once per observed batch, shorter horizons
    read from its first frames: CSS's short-term rows on windows its long-term rows already
    scored (H3.6M's are the same) cost nothing more, and the numbers are the same (the
    rollout is autoregressive)."""
    last: dict = {}

    def f(observed, t_out):
        key = observed.tobytes()
        if key not in last:
            last.clear()
            last[key] = predict(observed, max(t_out, t_model))
        return last[key][:, :t_out].copy()
    return f


def _mean(a, b):
    def f(observed: np.ndarray, t_out: int) -> np.ndarray:
        return 0.5 * (a(observed, t_out) + b(observed, t_out))
    return f


def _predictors(run: RunConfig, data_id: str, iteration: int, device: str) -> dict:
    """name -> Predictor: the run's snapshot (and the mean of its two upstream models)."""
    out = {MODEL: predictor(load_snapshot(run, data_id, iteration, device), device)}
    if get_family(run.family).fixed_horizon:  # its shorter rows: the first frames of its rollout
        out[MODEL] = first_frames(out[MODEL], run.t_out)
    if len(run.upstream) == 2:
        a, b = (predictor(load_snapshot(u.run, data_id, u.iteration, device), device)
                for u in run.upstream)
        out[UPSTREAM_MEAN] = _mean(a, b)
    return out


def make_record(contents: Contents, ctx, train_seconds: float | None = None) -> Record:
    """Evaluate ``contents.run``'s snapshots (they must be in the run cache) into its record."""
    run, did = contents.run, ctx.data_id
    started = time.time()
    family = get_family(run.family)
    meta = {"key": run.key(did), "label": run.label(), "run": run.describe(), "family": run.family,
            "code_version": family.code_version, "data_id": did, "profile": ctx.profile.name,
            "seed": run.seed, "iterations": list(contents.iterations), "budgets": list(contents.budgets),
            "trained_to": contents.last,
            "tables": list(contents.tables), "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
            "commit": commit(), "train_wall_s": train_seconds, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    record = Record(meta)
    data = {a: run_eval_data(run, ctx.root, a) for a in contents.actions}
    tests = {p for _, ps in contents.readings for p in ps} - {TRAINING, VALIDATION}
    for it, protocols in contents.readings:
        predictors = _predictors(run, did, it, ctx.device)
        state = load_snapshot_state(run, did, it, map_location="cpu")
        if "weights" in state:  # the merging weights (Table 5)
            record.add(state["weights"].detach().cpu().numpy().astype(np.float32), kind="weights", iteration=it)
        for name, predict in predictors.items():
            for action in contents.actions:
                for protocol in protocols:
                    for t_out in contents.horizons:
                        ev = evaluate(data[action], action, protocol, t_out, predict, run.noise_std)
                        entry = dict(iteration=it, protocol=protocol, t_out=t_out, action=action,
                                     noise=run.noise_std, predictor=name, windows=len(ev.windows))
                        record.add(ev.errors.astype(ERROR_DTYPE), kind="errors", part="complete", **entry)
                        if contents.parts and name == MODEL and it in contents.budgets and protocol in tests:
                            _add_parts(record, ev, data[action].spec.euler, entry)
                        if name == MODEL and protocol == "srnn8" and it == contents.exported:
                            record.add(ev.pred.astype(np.float32), kind="prediction", **entry)
                            record.add(ev.windows.starts.astype(np.int64), kind="starts", **entry)
    log = pd.read_csv(run_dir(run, did) / "log.csv")
    for column, values in log.items():
        record.add(np.asarray(values, dtype=np.float64), kind="log", column=column)
    meta["eval_wall_s"] = round(time.time() - started, 1)
    return record


def _add_parts(record: Record, ev, euler, entry: dict) -> None:
    """Per body part: the per-window MoF on every test protocol (the branch gains), and on
    srnn8 the per-frame errors too (Figure 2's curves)."""
    partition = get_partition(ev.data.spec.name, "five")
    dims = [partition.metric_dims(g) for g in range(len(partition.names))]
    for part, errs in zip(partition.names, euler_part_errors(ev.pred, ev.target, euler, ev.observed, dims)):
        record.add(errs.mean(axis=1).astype(ERROR_DTYPE), kind="part_mof", part=part, **entry)
        if entry["protocol"] == "srnn8":
            record.add(errs.astype(ERROR_DTYPE), kind="errors", part=part, **entry)


def store_for(ctx) -> Store:
    """The profile's store: results/store/<profile> for real data, build/<...>/store otherwise."""
    return Store(ctx.out_dir / "store", ctx.profile.name)
