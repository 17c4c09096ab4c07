"""A run's model, whatever its family: built from its configuration, loaded from a
snapshot, turned into a predictor (normalized numpy in, numpy out).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from skelrepro.models.family import Build
from skelrepro.models.registry import get_family
from skelrepro.training.checkpoints import load_snapshot_state
from skelrepro.training.runs import RunConfig


def build(run: RunConfig, data_id: str = "", *, generators: list[torch.Generator] = (),
          device: str = "cpu", cache: Path | None = None) -> nn.Module:
    """The untrained model of ``run`` (a stack of ``len(generators)`` for a family that
    stacks; one model otherwise). A model that merges others reads its upstream runs'
    snapshots, frozen, so it needs ``data_id``."""
    _check_upstream(run)
    upstream = tuple(forecast(load_snapshot(u.run, data_id, u.iteration, device, cache))
                     for u in run.upstream)
    return get_family(run.family).build(Build(run.model, run.dataset, run.t_out, tuple(generators),
                                              upstream))


def _check_upstream(run: RunConfig) -> None:
    """The upstream runs are the families the model merges (its config's ``inputs``), on
    the same data, statistics and horizon."""
    families = tuple(u.run.family for u in run.upstream)
    inputs = getattr(run.model, "inputs", ())
    if families != inputs:
        raise ValueError(f"{run.label()}: merges {', '.join(inputs) or 'no'} models; its "
                         f"upstream runs are {', '.join(families) or 'none'}")
    # the predictions are merged in normalized space: same data, same statistics, same horizon
    same = ("dataset", "action", "t_out", "stats", "holdout", "train_rates")
    for u in run.upstream:
        if differ := [f for f in same if getattr(u.run, f) != getattr(run, f)]:
            raise ValueError(f"{run.label()}: upstream run {u.run.label()} differs in "
                             f"{', '.join(differ)}")


def load_snapshot(run: RunConfig, data_id: str, iteration: int, device: str = "cpu",
                  cache: Path | None = None) -> nn.Module:
    """``run``'s model at ``iteration`` (its snapshot must exist), in inference mode."""
    state = load_snapshot_state(run, data_id, iteration, cache, map_location=device)
    model = build(run, data_id, device=device, cache=cache)
    model.load_state_dict(state)
    return model.to(device).eval()


def forecast(model: nn.Module):
    """observed (B, S, D) -> predicted (B, T, D), normalized tensors, no gradient, no dropout."""
    model.eval()

    @torch.no_grad()
    def f(observed: torch.Tensor, t_out: int) -> torch.Tensor:
        return model.predict(observed, t_out)
    return f


def predictor(model: nn.Module, device: str = "cpu"):
    """A trained model as an evaluation.Predictor (numpy in, numpy float64 out)."""
    f = forecast(model)

    def predict(observed: np.ndarray, t_out: int) -> np.ndarray:
        x = torch.as_tensor(observed, dtype=torch.float32, device=device)
        return f(x, t_out).double().cpu().numpy()
    return predict
