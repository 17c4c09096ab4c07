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

from skelrepro.eval.protocol import SOURCE_LEN
from skelrepro.models.skelnet import StackedSkelNet
from skelrepro.training.checkpoints import RunFiles, log_due
from skelrepro.training.runs import POOLED, RunConfig, cache_root, load_for_run, run_seed
from skelrepro.training.sampler import TrainSampler


@dataclass
class _Member:
    run: RunConfig
    sampler: TrainSampler
    noise_rng: np.random.RandomState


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
    members = []
    for run in runs:
        data = load_for_run(run, root)
        sampler = TrainSampler(data, None if run.action == POOLED else run.action,
                               run.t_out, seed=run_seed(run, data_id, 0))
        members.append(_Member(run, sampler, np.random.RandomState(run_seed(run, data_id, 1))))
    generators = [torch.Generator(device=device).manual_seed(run_seed(r, data_id, 2)) for r in runs]
    model = StackedSkelNet(first.model, first.dataset, len(runs), generators).to(device)
    files = [RunFiles(r, data_id, cache, iterations, snapshots, checkpoint_every) for r in runs]
    starts = {_restore(f.resume(), model, i, m) for i, (f, m) in enumerate(zip(files, members))}
    if len(starts) > 1:
        raise ValueError(f"runs stacked in one group must resume from one iteration, got {sorted(starts)}")
    start = starts.pop()

    def draw() -> torch.Tensor:
        """(K, B, S + T, D): each run's own batch, noise on its observed frames at its own
        level (targets stay clean)."""
        size = first.train.batch_size
        if device == "cpu":
            batch = np.stack([m.sampler.batch(size) for m in members])
        else:  # gathered where the model is, from the same draws
            batch = torch.stack([m.sampler.labelled_batch_on(size, device)[0] for m in members])
        for i, m in enumerate(members):
            if m.run.noise_std:
                seen = batch[i, :, :SOURCE_LEN]
                noise = m.noise_rng.normal(0.0, m.run.noise_std, tuple(seen.shape))
                seen += noise if device == "cpu" else torch.as_tensor(noise, device=device)
        return torch.as_tensor(batch, dtype=torch.float32, device=device)

    optimizer = model.configure_optimizer(first.train)
    model.train()
    bar = tqdm(range(start, iterations), initial=start, total=iterations, disable=not progress,
               desc=f"{first.variant} {first.dataset} T={first.t_out} x{len(runs)}", mininterval=2)
    for it in bar:
        loss_k, mse_k = model.train_step(draw, first.t_out, optimizer)
        done = it + 1
        if log_due(done):
            for f, loss, mse in zip(files, loss_k.tolist(), mse_k.tolist()):
                f.log_row(done, {"loss": loss, "mse": mse})
            bar.set_postfix(mse=f"{float(mse_k.mean()):.4f}")
        for i, (f, m) in enumerate(zip(files, members)):
            f.after(done, lambda i=i: model.select(i).state_dict(),
                    lambda i=i, m=m: _checkpoint(model, i, m))
        if stop_after is not None and done >= stop_after:
            break
    bar.close()


def _checkpoint(model: StackedSkelNet, index: int, member: _Member) -> dict:
    """Model ``index``'s resume state (RunFiles adds the iteration and the log)."""
    return {"state": model.member_state(index), "dropout": model.dropout_rngs[index].state,
            "sampler": member.sampler.state(), "noise": member.noise_rng.get_state()}


def _restore(ckpt: dict | None, model: StackedSkelNet, index: int, member: _Member) -> int:
    if ckpt is None:
        return 0
    model.load_member(index, ckpt["state"])
    model.dropout_rngs[index].state = ckpt["dropout"]
    member.sampler.load_state(ckpt["sampler"])
    member.noise_rng.set_state(ckpt["noise"])
    return int(ckpt["iteration"])
