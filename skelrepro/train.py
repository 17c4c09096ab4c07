"""Training runs: many at once, deterministic, resumable.

SkelNet runs take the stacked fast path below; runs of every other family are trained one
per task by the generic loop of :mod:`engine`. Both share the cache layout and resume rules.

Runs whose models have the same shape are stacked into one :class:`StackedSkelNet` and
trained together; each keeps its own data sampler, initial weights, dropout masks, input
noise, gradient clip and L2 term, so its result does not depend on its companions. Every
run writes its own checkpoint every ``checkpoint_every`` iterations, so a killed job
resumes to bit-identical weights whatever the run is stacked with next time. Snapshots of
each run are written at the requested iterations. The step's gradients are hand-written
(:mod:`models.skelnet_backprop`, tested equal to autograd).
"""
from __future__ import annotations

import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from . import engine
from .checkpoints import (LOG_EVERY, atomic_save, checkpoint_path, resume_iteration, run_lock,
                          write_config, write_log)
from .models.skelnet import StackedSkelNet, parameter_count
from .models.skelnet_backprop import loss_and_grad
from .protocol import SOURCE_LEN, TrainSampler
from .runs import POOLED, RunConfig, cache_root, load_for_run, run_dir, run_seed, snapshot_path


def set_threads(n: int = 1) -> None:
    """One torch thread by default: two collapse on a busy 2-core machine (TOOLING §5.3)."""
    torch.set_num_threads(n)


@dataclass
class _Member:
    run: RunConfig
    sampler: TrainSampler
    noise_rng: np.random.RandomState
    log: list[dict]


def train_group(
    runs: list[RunConfig],
    root: str | Path,
    data_id: str,
    iterations: int,
    snapshots: tuple[int, ...] = (),
    cache: Path | None = None,
    device: str = "cpu",
    checkpoint_every: int = 1000,
    stop_after: int | None = None,
    progress: bool = True,
) -> None:
    """Train runs of one model shape to ``iterations``, saving snapshots on the way.

    ``stop_after`` ends the job early without a final checkpoint (tests use it to
    simulate a kill). Runs whose last snapshot already exists are skipped by the caller.
    """
    cache = cache or cache_root()
    first = runs[0]
    shape = (first.dataset, first.model, first.t_out, first.train)
    if any((r.dataset, r.model, r.t_out, r.train) != shape for r in runs):
        raise ValueError("runs stacked in one group must share dataset, model, horizon and training")
    snapshots = tuple(sorted(set(snapshots) | {iterations}))
    members = []
    for run in runs:
        data = load_for_run(run, root)
        sampler = TrainSampler(data, None if run.action == POOLED else run.action,
                               run.t_out, seed=run_seed(run, data_id, 0))
        members.append(_Member(run, sampler, np.random.RandomState(run_seed(run, data_id, 1)), []))
    generators = [torch.Generator(device=device).manual_seed(run_seed(r, data_id, 2)) for r in runs]
    model = StackedSkelNet(first.model, first.dataset, len(runs), generators).to(device)
    starts = set()
    for i, m in enumerate(members):
        path = checkpoint_path(m.run, data_id, cache)
        starts.add(_restore(torch.load(path, weights_only=False), model, i, m) if path.exists() else 0)
    if len(starts) > 1:
        raise ValueError(f"runs stacked in one group must resume from one iteration, got {sorted(starts)}")
    start = starts.pop()
    for run in runs:
        write_config(run, data_id, cache)

    tc = first.train
    model.train()
    bar = tqdm(range(start, iterations), initial=start, total=iterations, disable=not progress,
               desc=f"{first.variant} {first.dataset} T={first.t_out} x{len(runs)}", mininterval=2)
    for it in bar:
        batch = np.stack([m.sampler.batch(tc.batch_size) for m in members])
        observed = batch[:, :, :SOURCE_LEN].copy()
        for i, m in enumerate(members):  # each run its own noise level (targets stay clean)
            if m.run.noise_std:
                observed[i] += m.noise_rng.normal(0.0, m.run.noise_std, observed[i].shape)
        obs = torch.as_tensor(observed, dtype=torch.float32, device=device)
        target = torch.as_tensor(batch[:, :, SOURCE_LEN:], dtype=torch.float32, device=device)
        loss_k, mse_k = _step(model, obs, target, tc)
        if (it + 1) % LOG_EVERY == 0 or it == 0:
            for m, loss, mse in zip(members, loss_k.tolist(), mse_k.tolist()):
                m.log.append({"iteration": it + 1, "loss": loss, "mse": mse})
            bar.set_postfix(mse=f"{float(mse_k.mean()):.4f}")
        done = it + 1
        if done in snapshots:
            for i, m in enumerate(members):
                atomic_save({"state": model.select(i).state_dict(), "iteration": done,
                              "config": m.run.describe()},
                             snapshot_path(m.run, data_id, done, cache))
                write_log(m.log, run_dir(m.run, data_id, cache) / "log.csv")
        if done % checkpoint_every == 0 or done == iterations:
            for i, m in enumerate(members):
                atomic_save(_checkpoint(done, model, i, m), checkpoint_path(m.run, data_id, cache))
        if stop_after is not None and done >= stop_after:
            break
    bar.close()


def _step(model: StackedSkelNet, obs, target, tc) -> tuple[torch.Tensor, torch.Tensor]:
    """One SGD step for every stacked model (hand-written gradients); per-model (loss, mse)."""
    dropout = model.draw_dropout(target.shape[2], target.shape[1])
    loss, mse = loss_and_grad(model, obs, target, tc.l2, dropout)
    _clipped_sgd(model, tc)
    return loss, mse


def _autograd_step(model: StackedSkelNet, obs, target, tc, dropout=None):
    """The same step through autograd: the reference the hand-written one is tested against."""
    model.zero_grad(set_to_none=True)
    pred = model.rollout(obs, target.shape[2], dropout)
    mse = (pred - target).pow(2).mean(dim=(1, 2, 3))
    loss = mse + tc.l2 * 0.5 * model.per_model_sq_norm()
    loss.sum().backward()
    _clipped_sgd(model, tc)
    return loss.detach(), mse.detach()


def _clipped_sgd(model: StackedSkelNet, tc) -> None:
    """Plain SGD with each model's gradient clipped to global norm ``tc.clip`` on its own."""
    with torch.no_grad():
        params = list(model.parameters())
        sq = sum(p.grad.reshape(model.k, -1).pow(2).sum(dim=1) for p in params)
        scale = tc.clip / torch.clamp(sq.sqrt(), min=tc.clip)
        for p in params:
            g = p.grad.reshape(model.k, -1) * scale[:, None]
            p.sub_(tc.lr * g.reshape(p.shape))


def _checkpoint(done: int, model: StackedSkelNet, index: int, member: _Member) -> dict:
    return {
        "iteration": done,
        "state": model.member_state(index),
        "dropout": model.dropout_rngs[index].state,
        "sampler": member.sampler.state(),
        "noise": member.noise_rng.get_state(),
        "log": member.log,
    }


def _restore(ckpt: dict, model: StackedSkelNet, index: int, member: _Member) -> int:
    model.load_member(index, ckpt["state"])
    model.dropout_rngs[index].state = ckpt["dropout"]
    member.sampler.load_state(ckpt["sampler"])
    member.noise_rng.set_state(ckpt["noise"])
    member.log = list(ckpt["log"])
    return int(ckpt["iteration"])


def plan_groups(runs: list[RunConfig], jobs: int,
                starts: dict[RunConfig, int] | None = None) -> list[list[RunConfig]]:
    """Stack runs of one shape that resume from the same iteration (``starts``, default 0);
    split big groups while that shortens the schedule on ``jobs`` workers (longest group
    first, each to the least loaded worker)."""
    starts = starts or {}
    by_shape: dict = {}
    for r in runs:
        key = (r.dataset, r.model, r.t_out, r.train, starts.get(r, 0))
        by_shape.setdefault(key, []).append(r)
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
# 18-20 ms per model-iteration up to K = 15 plain SkelNets (5.6M), 38 ms at K = 77


def _chunks(group: list[RunConfig]) -> list[list[RunConfig]]:
    """Split a shape's runs into stacks of at most MAX_STACK_PARAMETERS, evenly."""
    per_run = parameter_count(group[0].variant, group[0].dataset)
    n = -(-len(group) * per_run // MAX_STACK_PARAMETERS)
    size = -(-len(group) // n)
    return [group[i:i + size] for i in range(0, len(group), size)]


def _cost(group: list[RunConfig]) -> int:
    """Work of a group: runs x rollout length x parameters (the matmuls dominate)."""
    return len(group) * group[0].t_out * parameter_count(group[0].variant, group[0].dataset)


def _makespan(groups: list[list[RunConfig]], jobs: int) -> int:
    load = [0] * jobs
    for g in groups:
        load[load.index(min(load))] += _cost(g)
    return max(load)


def watch_parent(parent: int, every: float = 2.0) -> None:
    """Pool initializer: end this worker when its parent dies. A spawned worker would
    otherwise outlive a killed ``train`` and go on training, unseen (saves are atomic, so
    stopping it at any point leaves no half-written file)."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)
    threading.Thread(target=watch, daemon=True).start()


def _worker(args) -> bool:
    """Train one planned group if this process gets the lock of each of its runs (runs
    finished elsewhere meanwhile are dropped). False: a run was taken by another process,
    or a stacked run moved since the plan; the caller plans again."""
    set_threads(1)
    runs, root, data_id, iterations, snapshots, cache, device, progress, starts = args
    with ExitStack() as held:
        if not all(held.enter_context(run_lock(r, data_id, cache)) for r in runs):
            return False
        runs = [r for r in runs if not snapshot_path(r, data_id, iterations, cache).exists()]
        if not runs:
            return True
        if runs[0].family != "skelnet":
            (run,) = runs
            engine.train_run(run, root, data_id, iterations, snapshots, cache, device,
                             progress=progress)
        elif any(resume_iteration(r, data_id, cache) != starts[r] for r in runs):
            return False
        else:
            train_group(runs, root, data_id, iterations, snapshots, cache, device,
                        progress=progress)
    return True


def train_runs(
    runs: list[RunConfig],
    root: str | Path,
    data_id: str,
    iterations: int,
    snapshots: tuple[int, ...] = (),
    cache: Path | None = None,
    device: str = "cpu",
    jobs: int = 1,
    progress: bool = True,
) -> None:
    """Train every run that has no snapshot at ``iterations`` yet (others are reused).

    ``jobs`` > 1 runs groups in that many processes with one torch thread each. Each run is
    locked while it trains, from the moment its task starts: a second ``train`` sharing the
    cache trains the runs this one has not reached, then waits for the rest and reuses what
    they became.
    """
    cache = cache or cache_root()

    def pending() -> list[RunConfig]:
        return [r for r in runs if not snapshot_path(r, data_id, iterations, cache).exists()]

    while todo := pending():
        free = [r for r in todo if _unlocked(r, data_id, cache)]
        if not free or not _train_free(free, root, data_id, iterations, snapshots, cache,
                                        device, jobs, progress):
            # another process holds what is left: wait for one of its runs, then look again
            waiting = next((r for r in todo if r not in free), todo[0])
            print(f"waiting for another process training {waiting.label()}", flush=True)
            with run_lock(waiting, data_id, cache, wait=True):
                pass


def _unlocked(run: RunConfig, data_id: str, cache: Path) -> bool:
    with run_lock(run, data_id, cache) as got:
        return got


def _train_free(todo: list[RunConfig], root, data_id: str, iterations: int,
                snapshots: tuple[int, ...], cache: Path, device: str, jobs: int,
                progress: bool) -> bool:
    """Plan and train ``todo`` (runs no other process held a moment ago); each task locks
    its runs as it starts. Returns whether any task trained."""
    starts = {r: resume_iteration(r, data_id, cache) for r in todo}
    past = [r for r in todo if starts[r] >= iterations  # (not just finished elsewhere)
            and not snapshot_path(r, data_id, iterations, cache).exists()]
    if past:
        raise ValueError(f"{run_dir(past[0], data_id, cache)}: trained to {starts[past[0]]:,} "
                         f"iterations without keeping a snapshot at {iterations:,} (and "
                         f"{len(past) - 1} more runs); the plan must list it among the snapshots")
    stacked = [r for r in todo if r.family == "skelnet"]
    # engine runs first: one big model each, the longest tasks
    groups = [[r] for r in todo if r.family != "skelnet"]
    groups += plan_groups(stacked, jobs, starts) if stacked else []
    tasks = [(g, str(root), data_id, iterations, snapshots, cache, device, progress, starts)
             for g in groups]
    if jobs <= 1 or len(groups) == 1:
        return any([_worker(t) for t in tasks])
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"),
                             initializer=watch_parent, initargs=(os.getpid(),)) as pool:
        return any(list(pool.map(_worker, tasks)))  # list: every task's error surfaces
