"""Filling the results store in bounded steps: ``python -m skelrepro train --hours H``.

The queue is every run of the plan whose record is missing, in a fixed priority order
(FILL_ORDER, then the deferred families). A run whose snapshots are in the run cache is
evaluated at once; the others are trained first. A run that merges upstream models is one
unit with whichever of its upstream runs the cache lacks, so a stop never leaves a chain
half trained. Consecutive runs of one signature train together (SkelNet stacks them).

A unit starts only if its estimated time (measured speeds x SLOWDOWN) fits in what is left
of the H hours; at the deadline whatever is training is stopped. Each record is written
atomically as soon as its run is evaluated, so a stop loses at most the runs in progress
(and their checkpoints stay in the run cache, for a next step on the same machine).
"""
from __future__ import annotations

import signal
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field

from skelrepro.experiments.cost import Speeds, done_iterations, load_speeds
from skelrepro.experiments.plan import tables as all_tables
from skelrepro.experiments.records import Contents, contents_for, make_record, store_for
from skelrepro.models.registry import get_family
from skelrepro.store.record import StoreError
from skelrepro.training.checkpoints import run_lock
from skelrepro.training.executors import LocalPool
from skelrepro.training.runs import RunConfig, snapshot_path
from skelrepro.training.loop import TrainRequest
from skelrepro.training.scheduler import plan_groups, train_runs

# What readers miss first: notebook 04's and 08's runs (their tables are the stale ones),
# then the rest in the notebooks' order.
FILL_ORDER = ("crnn_curve", "skeltnet", "rrnn_curve", "baselines", "css_curve", "skelnet",
              "table3", "table3_budget", "table4", "table4_variance", "cmu_gap", "table4_baselines")
SLOWDOWN = 1.3  # measured speeds.json times against this kind of machine (no AMX, shared cores)
RECORD_LOCK = "record.lock"  # held while a run is trained and evaluated for its record
EVAL_MARGIN_S = 120  # what a unit's records take to evaluate, at most, on the cpu profile


class Deadline(Exception):
    """The H hours are up."""


@dataclass
class Unit:
    """Runs trained (in this order of targets) and then evaluated together."""

    train: list[tuple[RunConfig, int, tuple[int, ...]]]  # (run, target, snapshots kept)
    record: list[Contents]  # the runs whose records it writes

    def signature(self) -> tuple | None:
        """Units of one signature train together (a single plain run each)."""
        if len(self.train) != 1 or len(self.record) != 1:
            return None
        run, target, snaps = self.train[0]
        return (run.family, run.dataset, run.model, run.t_out, run.train, target, snaps)


@dataclass
class FillReport:
    recorded: list[str] = field(default_factory=list)  # run labels whose records were written
    skipped: list[str] = field(default_factory=list)  # units that did not fit
    stopped: str = ""  # why it stopped early
    seconds: float = 0.0
    core_seconds_trained: float = 0.0  # estimated from the speeds, for the closing note


def tier(c: Contents) -> tuple[bool, int]:
    """A run's place in the fill: the families filled last (``Family.fill_last``) after the
    others, then its first job in FILL_ORDER."""
    rank = {t: i for i, t in enumerate(FILL_ORDER)}
    return get_family(c.run.family).fill_last, min(rank.get(t, len(rank)) for t in c.tables)


def ordered(contents: dict[RunConfig, Contents]) -> list[Contents]:
    """Every run's contents in fill order (stable: the plan's order within a job)."""
    return sorted(contents.values(), key=tier)


def units(ctx, contents: dict[RunConfig, Contents], held: dict[str, int]) -> list[Unit]:
    """The queue: a unit per run without a record that reaches its contents (``held``: key
    -> the iteration its record was evaluated up to)."""
    did, out = ctx.data_id, []
    for c in ordered(contents):
        if held.get(c.run.key(did), -1) >= c.last:
            continue
        chain = [(u.run, u.iteration, (u.iteration,)) for u in c.run.upstream
                 if not snapshot_path(u.run, did, u.iteration).exists()]
        for i, (run, it, _) in enumerate(chain):  # an upstream run keeps every snapshot its record reads
            if run in contents:
                own = contents[run]
                chain[i] = (run, max(it, own.last), tuple(sorted({it, *own.iterations})))
        out.append(Unit([*chain, (c.run, c.last, c.iterations)], [c]))
    return out


def batches(queue: list[Unit], tier=lambda unit: 0, width: int | None = None) -> list[Unit]:
    """Units of one signature and one ``tier`` (their place in FILL_ORDER) merged into one
    batch, at the place of the first. SkelNet stacks a whole batch. Other families' batches
    hold at most ``width`` runs (one per worker), so that each run's record is written as
    soon as its worker is free, not when the last of many finishes. A unit without a
    signature (a chain) stays on its own, after what it reads."""
    out: list[Unit] = []
    open_batches: dict[tuple, Unit] = {}
    for unit in queue:
        sig = unit.signature()
        key = (tier(unit), sig)
        if sig is not None and key in open_batches:
            batch = open_batches[key]
            batch.train += unit.train
            batch.record += unit.record
            if not get_family(sig[0]).stacks and width is not None and len(batch.record) >= width:
                del open_batches[key]
            continue
        batch = Unit(list(unit.train), list(unit.record))
        out.append(batch)
        if sig is not None and (get_family(sig[0]).stacks or width is None or width > 1):
            open_batches[key] = batch
    return out


def seconds_left(unit: Unit, did: str, speeds: Speeds, workers: int,
                 slowdown: float | None = None) -> tuple[float, float]:
    """(wall seconds, core seconds) to train ``unit`` at the measured speeds x ``slowdown``
    (SLOWDOWN unless given)."""
    slowdown = SLOWDOWN if slowdown is None else slowdown
    each = [(target - done_iterations(run, target, did)) * speeds.of(run) / 1000 * slowdown
            for run, target, _ in unit.train]
    core = sum(each)
    chained = len({r.family for r, _, _ in unit.train}) > 1  # upstream first, then the merge
    wall = core if chained else max(max(each, default=0.0), core / max(1, workers))
    return wall, core


def first_stacks(unit: Unit, did: str, workers: int) -> tuple[Unit, Unit | None]:
    """A SkelNet batch's first ``workers`` stacks (as its training would stack them) and the
    rest: each stack's records are then written when that stack is done, not when the last
    of several is."""
    runs = [run for run, _, _ in unit.train]
    if len(runs) != len(unit.record) or len(runs) == 1 or not get_family(runs[0].family).stacks:
        return unit, None
    target = unit.train[0][1]
    groups = plan_groups(runs, 1, {r: done_iterations(r, target, did) for r in runs})
    head = {r for g in groups[:workers] for r in g}
    if len(head) == len(runs):
        return unit, None
    pick = lambda keep: Unit([t for t in unit.train if (t[0] in head) == keep],  # noqa: E731
                             [c for c in unit.record if (c.run in head) == keep])
    return pick(True), pick(False)


def split_to_fit(unit: Unit, did: str, speeds: Speeds, workers: int, left: float) -> tuple[Unit, Unit | None]:
    """The longest head of a batch whose training fits in ``left`` seconds, and the rest."""
    if len(unit.train) != len(unit.record) or len(unit.train) == 1:
        return unit, None
    for n in range(len(unit.train), 0, -1):
        head = Unit(unit.train[:n], unit.record[:n])
        if seconds_left(head, did, speeds, workers)[0] + EVAL_MARGIN_S <= left:
            rest = Unit(unit.train[n:], unit.record[n:]) if n < len(unit.train) else None
            return head, rest
    return unit, None


@contextmanager
def deadline_at(when: float):
    """Raise Deadline in this (main) thread at ``when`` (time.monotonic(); inf: never)."""
    if when == float("inf"):
        yield
        return

    def ring(signum, frame):
        raise Deadline()
    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, max(0.001, when - time.monotonic()))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def fill(ctx, hours: float | None, tables: tuple[str, ...] | None = None, executor=None,
         progress: bool = False, log=print) -> FillReport:
    """Train and evaluate the missing records of ``tables`` for at most ``hours`` (None:
    until every one is made)."""
    start = time.monotonic()
    end = start + hours * 3600 if hours is not None else float("inf")
    executor = executor or LocalPool(ctx.jobs)
    store, speeds, did = store_for(ctx), load_speeds(), ctx.data_id
    tables = all_tables() if tables is None else tables
    contents = contents_for(ctx, tables)
    if hours is None:  # nothing waits on an estimate: a family with no measured speed trains too
        speeds = speeds.assuming({c.run.family for c in contents.values()})
    report = FillReport()
    queue = batches(units(ctx, contents, store.trained_to()), lambda u: tier(u.record[-1]), executor.workers())
    log(f"{ctx.profile.name}: {len(contents)} records planned, {len(store.keys())} held; "
        f"{sum(len(u.record) for u in queue)} to make" + (f" in {hours:g} h" if hours is not None else ""))
    if queue and ctx.root is None:
        missing = [c.run.label() for u in queue for c in u.record]
        raise StoreError(f"{store.folder}: {len(missing)} records of {', '.join(tables)} are missing "
                         f"(first: {missing[0]}); training them needs the data: run with --data")
    deferred: list[Unit] = []  # units another ``train --hours`` holds: their turn comes last
    try:
        with deadline_at(end):
            while queue or deferred:
                waiting = not queue
                unit = queue.pop(0) if queue else deferred.pop(0)
                with ExitStack() as held:
                    got = [held.enter_context(run_lock(c.run, did, name=RECORD_LOCK, wait=waiting))
                           for c in unit.record]
                    if not all(got):
                        deferred.append(unit)
                        continue
                    unit = _without_records(unit, store, did)
                    if not unit.record:  # made meanwhile by another process
                        continue
                    unit, others = first_stacks(unit, did, executor.workers())
                    left = end - time.monotonic()
                    unit, rest = split_to_fit(unit, did, speeds, executor.workers(), left)
                    queue[:0] = [u for u in (rest, others) if u is not None]
                    wall, _ = seconds_left(unit, did, speeds, executor.workers())
                    if wall + EVAL_MARGIN_S > left:
                        report.skipped += [c.run.label() for c in unit.record]
                        continue
                    at_speeds = seconds_left(unit, did, speeds, executor.workers(), slowdown=1.0)[1]
                    began = time.monotonic()
                    _train(unit, ctx, executor, progress)
                    trained_s = time.monotonic() - began
                    report.core_seconds_trained += at_speeds
                    for c in unit.record:
                        path = store.write(make_record(c, ctx, train_seconds=round(trained_s, 1)))
                        ctx.keep_card()
                        report.recorded.append(c.run.label())
                        log(f"record {path.name}: {c.run.label()} ({path.stat().st_size / 1024:.0f} KB)")
    except Deadline:
        report.stopped = f"the {hours:g} h were up; the runs in progress stay in the run cache"
    report.seconds = time.monotonic() - start
    if report.skipped and not report.stopped:
        report.stopped = f"{len(report.skipped)} runs did not fit in what was left"
    log(f"{len(report.recorded)} records written in {report.seconds / 3600:.2f} h"
        + (f"; stopped: {report.stopped}" if report.stopped else "; the store is complete"
           if not report.skipped else ""))
    return report


def _without_records(unit: Unit, store, did: str) -> Unit:
    """``unit`` less the runs whose record another process has written meanwhile."""
    held = store.trained_to([c.run.key(did) for c in unit.record])
    keep = [held.get(c.run.key(did), -1) < c.last for c in unit.record]
    if len(unit.train) == len(unit.record):  # a batch: one run trained per record
        return Unit([t for t, k in zip(unit.train, keep) if k], [c for c, k in zip(unit.record, keep) if k])
    return Unit(unit.train, [c for c, k in zip(unit.record, keep) if k])


def _train(unit: Unit, ctx, executor, progress: bool) -> None:
    """Train the unit's runs, upstream first (each target and its snapshots at once)."""
    groups: dict[tuple, list[RunConfig]] = {}
    order = []
    for run, target, snaps in unit.train:
        key = (bool(run.upstream), target, snaps)
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append(run)
    for key in sorted(order, key=lambda k: k[0]):  # the merging runs after what they read
        _, target, snaps = key
        todo = [r for r in groups[key] if not snapshot_path(r, ctx.data_id, target).exists()]
        if todo:
            request = TrainRequest(ctx.root, ctx.data_id, target, tuple(s for s in snaps if s < target),
                                   device=ctx.device, progress=progress)
            train_runs(todo, request, executor=executor)
