"""The training loop, one for every family: K runs of one shape trained as one model (K = 1
unless the family stacks, as SkelNet does).

It reads top to bottom: each run's sampler, random streams and files; the model from the
family's builder; its optimizer and schedule; the resume; then per iteration a batch per
run, the model's ``train_step``, the schedule's step, the log, the snapshots and
checkpoints that are due. The model owns its loss, its backward and its update
(models/family.py); the loop owns the data, the randomness and the files.

Each run keeps its own sampler, initial weights, dropout stream and input noise, seeded
from its key by its family's stream numbers, so its weights do not depend on the runs it
is stacked with, and a killed run resumes to bit-identical weights. A checkpoint is due
every ``checkpoint_every`` iterations and whenever ``checkpoint_seconds`` passed since the
last one (a CSS iteration takes seconds: a kill would otherwise lose up to half an hour).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from skelrepro.models.registry import get_family
from skelrepro.training.checkpoints import RunFiles, log_due
from skelrepro.training.runs import POOLED, RunConfig, cache_root, load_for_run, run_seed
from skelrepro.training.sampler import TrainSampler
from skelrepro.training.snapshots import build


@dataclass(frozen=True)
class TrainRequest:
    """What to train runs to, on which data, and where: everything but the runs."""

    root: str | Path  # the data folder
    data_id: str
    iterations: int
    snapshots: tuple[int, ...] = ()  # iterations whose weights are kept (besides the last)
    cache: Path | None = None  # the run cache (default: cache_root())
    device: str = "cpu"
    checkpoint_every: int = 1000
    checkpoint_seconds: float | None = 300.0
    progress: bool = True
    stop_after: int | None = None  # end early without a final checkpoint (tests: a kill)

    def where(self) -> Path:
        return self.cache or cache_root()


@dataclass
class _Member:
    """One run of the stack: its data sampler, its random streams, its files."""

    run: RunConfig
    sampler: TrainSampler
    noise: np.random.RandomState
    dropout: object  # its family's dropout stream (get_state / set_state)
    files: RunFiles

    def batch(self, size: int, device: str):
        """(windows, actions): its own batch, noise on the observed frames (targets clean)."""
        if device == "cpu":
            windows, actions = self.sampler.labelled_batch(size)
        else:  # gathered where the model is, from the same draws
            windows, actions = self.sampler.labelled_batch_on(size, device)
        if self.run.noise_std:
            seen = windows[:, : self.run.model.observed]
            more = self.noise.normal(0.0, self.run.noise_std, tuple(seen.shape))
            seen += more if device == "cpu" else torch.as_tensor(more, device=device)
        return windows, actions


def train(runs: list[RunConfig], request: TrainRequest) -> None:
    """Train ``runs`` (one run, or runs of one shape for a family that stacks) to
    ``request.iterations``, resuming from their checkpoints, keeping the snapshots."""
    family, first, r = get_family(runs[0].family), runs[0], request
    _check(runs, family)
    cache, streams = r.where(), family.streams
    members = []
    for run in runs:
        data = load_for_run(run, r.root)
        sampler = TrainSampler(data, None if run.action == POOLED else run.action, run.t_out,
                               seed=run_seed(run, r.data_id, streams["sampler"]),
                               source_len=run.model.observed)
        members.append(_Member(
            run, sampler, np.random.RandomState(run_seed(run, r.data_id, streams["noise"])),
            family.dropout_stream(run_seed(run, r.data_id, streams["dropout"]), r.device),
            RunFiles(run, r.data_id, cache, r.iterations, r.snapshots, r.checkpoint_every)))
    weights = [torch.Generator().manual_seed(run_seed(run, r.data_id, streams["weights"])) for run in runs]
    model = build(first, r.data_id, generators=weights, device=r.device, cache=cache).to(r.device)
    optimizer, schedule = model.configure_optimizer()
    start = _resume(members, model, optimizer, schedule, family.stacks)

    def draw():
        """A stack's windows (K, B, S + T, D) and actions (K lists), or one run's (B, ...)."""
        batches = [m.batch(first.train.batch_size, r.device) for m in members]
        stack = np.stack if r.device == "cpu" else torch.stack
        windows = stack([w for w, _ in batches]) if family.stacks else batches[0][0]
        actions = [a for _, a in batches] if family.stacks else batches[0][1]
        return torch.as_tensor(windows, dtype=torch.float32, device=r.device), actions

    dropout = [m.dropout for m in members] if family.stacks else members[0].dropout
    model.train()
    bar = tqdm(range(start, r.iterations), initial=start, total=r.iterations, disable=not r.progress,
               desc=first.label() if len(runs) == 1 else f"{first.variant} {first.dataset} "
               f"T={first.t_out} x{len(runs)}", mininterval=2)
    saved = time.monotonic()
    for it in bar:
        loss = model.train_step(draw, first.t_out, optimizer, dropout).detach()
        schedule.step()
        done = it + 1
        if log_due(done):
            terms = {k: v.reshape(-1).tolist() for k, v in getattr(model, "terms", {}).items()}
            for i, (m, value) in enumerate(zip(members, loss.reshape(-1).tolist())):
                m.files.log_row(done, {"loss": value, **{k: v[i] for k, v in terms.items()}})
            bar.set_postfix(loss=f"{float(loss.mean()):.4f}")
        timed = r.checkpoint_seconds is not None and time.monotonic() - saved >= r.checkpoint_seconds
        for i, m in enumerate(members):
            if m.files.after(done, lambda i=i: model.member(i).state_dict(),
                             lambda i=i, m=m: _checkpoint(model, i, m, optimizer, schedule, family.stacks),
                             timed):
                saved = time.monotonic()
        if r.stop_after is not None and done >= r.stop_after:
            break
    bar.close()


def _check(runs: list[RunConfig], family) -> None:
    first = runs[0]
    if len(runs) > 1 and not family.stacks:
        raise ValueError(f"{first.label()}: a {family.name} run trains alone (its family does not stack)")
    shape = (first.family, first.dataset, first.model, first.t_out, first.train)
    if any((r.family, r.dataset, r.model, r.t_out, r.train) != shape for r in runs):
        raise ValueError("runs stacked in one group must share family, dataset, model, horizon and training")
    if first.noise_std and first.upstream:
        raise ValueError(f"{first.label()}: a model that merges others reads frozen predictions; "
                         "input noise belongs to its upstream runs")


def _checkpoint(model, index: int, member: _Member, optimizer, schedule, stacks: bool) -> dict:
    """Run ``index``'s resume state (RunFiles adds the iteration and the log). A stack's
    optimizer keeps no state (models/family.py), so only a lone model's is saved."""
    state = {"state": model.member(index).state_dict(), "sampler": member.sampler.state(),
             "dropout": member.dropout.get_state(), "noise": member.noise.get_state()}
    if not stacks:
        state |= {"optimizer": optimizer.state_dict(), "schedule": schedule.state_dict()}
    return state


def _resume(members: list[_Member], model, optimizer, schedule, stacks: bool) -> int:
    """Every run's checkpoint restored; the iteration they resume from (one for a stack)."""
    starts = set()
    for i, m in enumerate(members):
        ckpt = m.files.resume()
        if ckpt is None:
            starts.add(0)
            continue
        model.load_member(i, ckpt["state"])
        m.sampler.load_state(ckpt["sampler"])
        m.dropout.set_state(ckpt["dropout"])
        if "noise" in ckpt:  # checkpoints from before input noise have none (and need none)
            m.noise.set_state(ckpt["noise"])
        if not stacks:
            optimizer.load_state_dict(ckpt["optimizer"])
            schedule.load_state_dict(ckpt["schedule"])
        starts.add(int(ckpt["iteration"]))
    if len(starts) > 1:
        raise ValueError(f"runs stacked in one group must resume from one iteration, got {sorted(starts)}")
    return starts.pop()
