"""Training one run of a family whose model owns its loss and optimizer (C-RNN today; the
Merging network, RRNN and CSS later). SkelNet keeps its stacked fast path (``train.py``).

The loop is the same for every family and reads top to bottom: draw a batch, the model's
loss, backward, clip the global gradient norm, the model's optimizer and schedule step.
A run checkpoints itself (weights, optimizer and schedule state, its sampler and dropout
generators, its log) every ``checkpoint_every`` iterations, so a killed run resumes to
bit-identical weights; snapshots are written at the requested iterations.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from .checkpoints import LOG_EVERY, atomic_save, checkpoint_path, write_config, write_log
from .data.specs import get_spec
from .models.crnn import CRNN
from .protocol import TrainSampler
from .runs import POOLED, RunConfig, cache_root, load_for_run, run_dir, run_seed, snapshot_path



def build(run: RunConfig, generator: torch.Generator | None = None) -> nn.Module:
    """The untrained model of ``run`` (its family's constructor, on the dataset's dims)."""
    dim = len(get_spec(run.dataset).used_dims)
    if run.family == "crnn":
        return CRNN(run.model, dim, generator)
    raise ValueError(f"{run.family!r} runs are not trained by the engine (SkelNet: train.py)")


def predictor(model: nn.Module, device: str = "cpu"):
    """An evaluation.Predictor: free-running from the last observed frame, no dropout."""
    model.eval()

    def predict(observed: np.ndarray, t_out: int) -> np.ndarray:
        seed = torch.as_tensor(observed[:, -1], dtype=torch.float32, device=device)
        with torch.no_grad():
            return model.rollout(seed, t_out).double().cpu().numpy()
    return predict


def train_run(run: RunConfig, root: str | Path, data_id: str, iterations: int,
              snapshots: tuple[int, ...] = (), cache: Path | None = None, device: str = "cpu",
              checkpoint_every: int = 1000, stop_after: int | None = None,
              progress: bool = True) -> None:
    """Train ``run`` to ``iterations`` (resuming from its checkpoint), keeping snapshots.
    ``stop_after`` ends early without a final checkpoint (tests use it to simulate a kill)."""
    if run.noise_std:
        raise ValueError(f"{run.label()}: input noise is applied by SkelNet's trainer only so far")
    if set(run.train.changes()) - {"batch_size"}:
        raise ValueError(f"{run.label()}: a {run.family} run's optimisation is its model config's "
                         f"(models/{run.family}.py); RunConfig.train sets only batch_size here")
    cache = cache or cache_root()
    data = load_for_run(run, root)
    # windows as long as the family's official code drew them (the C-RNN: 10 + T frames)
    sampler = TrainSampler(data, None if run.action == POOLED else run.action, run.t_out,
                           seed=run_seed(run, data_id, 0), source_len=run.model.observed)
    # streams: 0 the sampler, 1 dropout (SkelNet: its input noise), 2 the initial weights
    model = build(run, torch.Generator().manual_seed(run_seed(run, data_id, 2))).to(device)
    dropout = torch.Generator(device=device).manual_seed(run_seed(run, data_id, 1))
    optimizer, schedule = model.configure_optimizer()
    start, log = 0, []
    ckpt_path = checkpoint_path(run, data_id, cache)
    if ckpt_path.exists():
        ckpt = torch.load(ckpt_path, weights_only=False)
        model.load_state_dict(ckpt["state"])
        optimizer.load_state_dict(ckpt["optimizer"])
        schedule.load_state_dict(ckpt["schedule"])
        sampler.load_state(ckpt["sampler"])
        dropout.set_state(ckpt["dropout"])
        start, log = int(ckpt["iteration"]), list(ckpt["log"])
    write_config(run, data_id, cache)
    snapshots = set(snapshots) | {iterations}

    model.train()
    bar = tqdm(range(start, iterations), initial=start, total=iterations, disable=not progress,
               desc=run.label(), mininterval=2)
    for it in bar:
        batch = torch.as_tensor(sampler.batch(run.train.batch_size), dtype=torch.float32, device=device)
        loss = model.loss(batch, run.t_out, dropout)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(model.parameters(), model.config.clip)
        optimizer.step()
        schedule.step()
        done = it + 1
        if done % LOG_EVERY == 0 or it == 0:
            log.append({"iteration": done, "loss": loss.item()})
            bar.set_postfix(loss=f"{loss.item():.4f}")
        if done in snapshots:
            atomic_save({"state": model.state_dict(), "iteration": done, "config": run.describe()},
                        snapshot_path(run, data_id, done, cache))
            write_log(log, run_dir(run, data_id, cache) / "log.csv")
        if done % checkpoint_every == 0 or done == iterations:
            atomic_save({"iteration": done, "state": model.state_dict(),
                         "optimizer": optimizer.state_dict(), "schedule": schedule.state_dict(),
                         "sampler": sampler.state(), "dropout": dropout.get_state(), "log": log},
                        ckpt_path)
        if stop_after is not None and done >= stop_after:
            break
    bar.close()


def load_snapshot(run: RunConfig, path: Path, device: str = "cpu") -> nn.Module:
    """A snapshot of an engine-trained run, in inference mode."""
    model = build(run)
    model.load_state_dict(torch.load(path, map_location=device)["state"])
    return model.to(device).eval()
