"""The generic training loop, for every family whose model owns its loss and optimizer
(the C-RNN, the Merging network, RRNN, CSS); SkelNet takes the stacked path
(:mod:`skelrepro.training.stacked`).

The loop reads top to bottom: draw a batch, the model's loss, backward, clip the global
gradient norm, the model's optimizer and schedule step. A GAN's iteration is two updates
in order, each on its own batch, so CSS owns that step (``train_step``, given a way to
draw labelled batches); the schedule and checkpoints are the loop's as for every family.
A run checkpoints itself (weights, optimizer and schedule state, its sampler and dropout
generators, its log) every ``checkpoint_every`` iterations, and also whenever
``checkpoint_seconds`` of training passed since the last save (a CSS iteration takes
~2 s: a kill would otherwise lose up to half an hour), so a killed run resumes to
bit-identical weights; snapshots are written at the requested iterations.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from skelrepro.training.checkpoints import RunFiles, log_due
from skelrepro.training.runs import POOLED, RunConfig, cache_root, load_for_run, run_seed
from skelrepro.training.sampler import TrainSampler
from skelrepro.training.snapshots import build


def train_run(run: RunConfig, root: str | Path, data_id: str, iterations: int,
              snapshots: tuple[int, ...] = (), cache: Path | None = None, device: str = "cpu",
              checkpoint_every: int = 1000, stop_after: int | None = None,
              progress: bool = True, checkpoint_seconds: float = 300.0) -> None:
    """Train ``run`` to ``iterations`` (resuming from its checkpoint), keeping snapshots.
    ``stop_after`` ends early without a final checkpoint (tests use it to simulate a kill)."""
    if run.noise_std and run.family == "merging":
        raise ValueError(f"{run.label()}: a Merging network reads frozen predictions; input "
                         "noise belongs to its upstream runs")
    if set(run.train.changes()) - {"batch_size"}:
        raise ValueError(f"{run.label()}: a {run.family} run's optimisation is its model config's "
                         f"(models/{run.family}.py); RunConfig.train sets only batch_size here")
    cache = cache or cache_root()
    data = load_for_run(run, root)
    # windows as long as the family's official code drew them (the C-RNN: 10 + T frames)
    sampler = TrainSampler(data, None if run.action == POOLED else run.action, run.t_out,
                           seed=run_seed(run, data_id, 0), source_len=run.model.observed)
    # streams: 0 the sampler, 1 dropout (SkelNet: its input noise), 2 the initial weights,
    # 3 the input noise (Table 4)
    model = build(run, data_id, generator=torch.Generator().manual_seed(run_seed(run, data_id, 2)),
                  device=device, cache=cache).to(device)
    dropout = torch.Generator(device=device).manual_seed(run_seed(run, data_id, 1))
    noise = np.random.RandomState(run_seed(run, data_id, 3))
    optimizer, schedule = model.configure_optimizer()
    files = RunFiles(run, data_id, cache, iterations, snapshots, checkpoint_every, checkpoint_seconds)
    start = 0
    if (ckpt := files.resume()) is not None:
        model.load_state_dict(ckpt["state"])
        optimizer.load_state_dict(ckpt["optimizer"])
        schedule.load_state_dict(ckpt["schedule"])
        sampler.load_state(ckpt["sampler"])
        dropout.set_state(ckpt["dropout"])
        if "noise" in ckpt:  # checkpoints before input noise have none (and need none)
            noise.set_state(ckpt["noise"])
        start = int(ckpt["iteration"])

    def draw() -> tuple[torch.Tensor, list[str]]:
        if device == "cpu":
            windows, actions = sampler.labelled_batch(run.train.batch_size)
        else:  # gathered where the model is, from the same draws
            windows, actions = sampler.labelled_batch_on(run.train.batch_size, device)
        if run.noise_std:  # on the observed frames, as SkelNet's trainer: targets stay clean
            seen = windows[:, : run.model.observed]
            more = noise.normal(0.0, run.noise_std, tuple(seen.shape))
            seen += more if device == "cpu" else torch.as_tensor(more, device=device)
        return torch.as_tensor(windows, dtype=torch.float32, device=device), actions

    model.train()
    bar = tqdm(range(start, iterations), initial=start, total=iterations, disable=not progress,
               desc=run.label(), mininterval=2)
    for it in bar:
        loss = model.train_step(draw, run.t_out, optimizer, dropout)
        schedule.step()
        done = it + 1
        if log_due(done):
            terms = {k: v.item() for k, v in getattr(model, "terms", {}).items()}
            files.log_row(done, {"loss": loss.item(), **terms})
            bar.set_postfix(loss=f"{loss.item():.4f}")
        files.after(done, model.state_dict, lambda: {
            "state": model.state_dict(), "optimizer": optimizer.state_dict(),
            "schedule": schedule.state_dict(), "sampler": sampler.state(),
            "dropout": dropout.get_state(), "noise": noise.get_state()})
        if stop_after is not None and done >= stop_after:
            break
    bar.close()
