"""The stacked SkelNet trainer: K runs of one shape trained as one batched model.

Each run keeps its own data sampler, initial weights, dropout masks, input noise, gradient
clip and L2 term, so its result does not depend on its companions. Every run writes its
own checkpoint every ``checkpoint_every`` iterations, so a killed job resumes to
bit-identical weights whatever the run is stacked with next time. The step's gradients
are hand-written (:mod:`skelrepro.models.skelnet_backprop`, tested equal to autograd).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import numpy as np
import torch
from tqdm import tqdm

from skelrepro.training.checkpoints import (LOG_EVERY, atomic_save, checkpoint_path, write_config,
    write_log)
from skelrepro.models.skelnet import StackedSkelNet
from skelrepro.models.skelnet_backprop import loss_and_grad
from skelrepro.eval.protocol import SOURCE_LEN
from skelrepro.training.sampler import TrainSampler
from skelrepro.training.runs import (POOLED, RunConfig, cache_root, load_for_run, run_dir,
    run_seed, snapshot_path)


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
