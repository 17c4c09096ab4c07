"""Training many runs at once: deterministic, resumable, shared between processes.

Runs of a family that stacks (SkelNet) are grouped by shape, each group one task; a run of
any other family is a task of its own. Every task trains through the one loop
(:mod:`skelrepro.training.loop`). The tasks
are packed onto the workers of an executor (:mod:`skelrepro.training.executors`: local
processes or a Dask cluster), and each run is locked while it trains, so two ``train``
processes, or two workers, can share one cache.
"""
from __future__ import annotations

from contextlib import ExitStack
from dataclasses import replace
from pathlib import Path

import torch

from skelrepro.models.registry import get_family
from skelrepro.training.checkpoints import resume_iteration, run_lock
from skelrepro.training.executors import DaskCluster, LocalPool
from skelrepro.training.loop import TrainRequest, train
from skelrepro.training.runs import RunConfig, run_dir, snapshot_path


def set_threads(n: int = 1) -> None:
    """One torch thread by default: each worker is one process, and two threads per process
    collapse on a busy 2-core machine."""
    torch.set_num_threads(n)


def plan_groups(runs: list[RunConfig], jobs: int,
                starts: dict[RunConfig, int] | None = None, device: str = "cpu") -> list[list[RunConfig]]:
    """Stack runs of one shape that resume from the same iteration (``starts``, default 0);
    split big groups while that shortens the schedule on ``jobs`` workers (longest group
    first, each to the least loaded worker). On an accelerator every run of a shape is one
    stack: the bigger the batched model, the better it is used."""
    starts = starts or {}
    by_shape: dict = {}
    for r in runs:
        key = (r.dataset, r.model, r.t_out, r.train, starts.get(r, 0))
        by_shape.setdefault(key, []).append(r)
    if device != "cpu":
        return sorted(by_shape.values(), key=_cost, reverse=True)
    groups = [chunk for g in by_shape.values() for chunk in _chunks(g)]
    groups = sorted(groups, key=_cost, reverse=True)
    while jobs > 1 and len(groups[0]) > 1:
        half = (len(groups[0]) + 1) // 2
        split = sorted(groups[1:] + [groups[0][:half], groups[0][half:]], key=_cost, reverse=True)
        if _makespan(split, jobs) >= _makespan(groups, jobs):
            break
        groups = split
    return groups


MAX_STACK_PARAMETERS = 6_000_000  # beyond this the stacked weights spill the cache: measured


def _chunks(group: list[RunConfig]) -> list[list[RunConfig]]:
    """Split a shape's runs into stacks of at most MAX_STACK_PARAMETERS, evenly."""
    per_run = get_family(group[0].family).parameter_count(group[0].variant, group[0].dataset)
    n = -(-len(group) * per_run // MAX_STACK_PARAMETERS)
    size = -(-len(group) // n)
    return [group[i:i + size] for i in range(0, len(group), size)]


def _cost(group: list[RunConfig]) -> int:
    """Work of a group: runs x rollout length x parameters (the matmuls dominate)."""
    return len(group) * group[0].t_out * get_family(group[0].family).parameter_count(group[0].variant, group[0].dataset)


def _makespan(groups: list[list[RunConfig]], jobs: int) -> int:
    load = [0] * jobs
    for g in groups:
        load[load.index(min(load))] += _cost(g)
    return max(load)


def _worker(task: tuple[list[RunConfig], TrainRequest]) -> bool:
    """Train one planned group if this process gets the lock of each of its runs (runs
    finished elsewhere meanwhile are dropped). False: a run was taken by another process,
    or a stacked run moved since the plan; the caller plans again."""
    set_threads(1)
    runs, request = task
    data_id, cache = request.data_id, request.cache
    with ExitStack() as held:
        if not all(held.enter_context(run_lock(r, data_id, cache)) for r in runs):
            return False
        runs = [r for r in runs if not snapshot_path(r, data_id, request.iterations, cache).exists()]
        if not runs:
            return True
        if len({resume_iteration(r, data_id, cache) for r in runs}) > 1:
            return False  # moved apart since the plan (a worker died between two saves)
        train(runs, request)
    return True


def train_runs(runs: list[RunConfig], request: TrainRequest, jobs: int = 1,
               executor: LocalPool | DaskCluster | None = None) -> None:
    """Train every run that has no snapshot at ``request.iterations`` yet (others are reused).

    The tasks run on ``executor``: by default ``jobs`` local processes with one torch thread
    each (executors.py). Each run is locked while it trains, from the moment its task
    starts: a second ``train`` sharing the cache trains the runs this one has not reached,
    then waits for the rest and reuses what they became.
    """
    request = replace(request, root=str(request.root), snapshots=tuple(request.snapshots),
                      cache=request.where())
    data_id, iterations, cache = request.data_id, request.iterations, request.cache
    executor = executor or LocalPool(jobs)

    def pending() -> list[RunConfig]:
        return [r for r in runs if not snapshot_path(r, data_id, iterations, cache).exists()]

    while todo := pending():
        free = [r for r in todo if _unlocked(r, data_id, cache)]
        if free and _train_free(free, request, executor):
            continue
        held = [r for r in todo if r not in free]
        if not held:  # nothing trained, nothing held: runs moved since the plan; plan again
            continue
        # another process holds what is left: wait for one of its runs, then look again
        print(f"waiting for another process training {held[0].label()}", flush=True)
        with run_lock(held[0], data_id, cache, wait=True):
            pass


def _unlocked(run: RunConfig, data_id: str, cache: Path) -> bool:
    with run_lock(run, data_id, cache) as got:
        return got


def _train_free(todo: list[RunConfig], request: TrainRequest,
                executor: LocalPool | DaskCluster) -> bool:
    """Plan and train ``todo`` (runs no other process held a moment ago); each task locks
    its runs as it starts. Returns whether any task trained."""
    data_id, iterations, cache = request.data_id, request.iterations, request.cache
    starts = {r: resume_iteration(r, data_id, cache) for r in todo}
    past = [r for r in todo if starts[r] >= iterations  # (not just finished elsewhere)
            and not snapshot_path(r, data_id, iterations, cache).exists()]
    if past:
        raise ValueError(f"{run_dir(past[0], data_id, cache)}: trained to {starts[past[0]]:,} "
                         f"iterations without keeping a snapshot at {iterations:,} (and "
                         f"{len(past) - 1} more runs); the plan must list it among the snapshots")
    stacked = [r for r in todo if get_family(r.family).stacks]
    # the runs that train alone first: one big model each, the longest tasks
    groups = [[r] for r in todo if not get_family(r.family).stacks]
    groups += plan_groups(stacked, executor.workers(), starts, request.device) if stacked else []
    tasks = [(g, request) for g in groups]
    with executor.open(len(tasks)) as pool:
        return any(list(pool.map(_worker, tasks)))  # list: every task's error surfaces
