"""A run's model, whatever its family: built from its configuration, loaded from a
snapshot, turned into a predictor (normalized numpy in, numpy out).
"""
from __future__ import annotations

from pathlib import Path
import numpy as np
import torch
from torch import nn

from skelrepro.data.io import DataError
from skelrepro.data.specs import get_spec
from skelrepro.models.crnn import CRNN
from skelrepro.models.css import CSS, PADDING
from skelrepro.models.merging import Merging
from skelrepro.models.rrnn import RRNN
from skelrepro.models.skelnet import StackedSkelNet
from skelrepro.training.runs import RunConfig, snapshot_path


def build(run: RunConfig, data_id: str = "", *, generator: torch.Generator | None = None,
          device: str = "cpu", cache: Path | None = None) -> nn.Module:
    """The untrained model of ``run`` on the dataset's dims (SkelNet: a stack of one). A
    Merging network reads its upstream runs' snapshots (frozen), so it needs ``data_id``."""
    dim = len(get_spec(run.dataset).used_dims)
    if run.family == "skelnet":
        return StackedSkelNet(run.model, run.dataset, 1, [generator or torch.Generator().manual_seed(0)])
    if run.family == "crnn":
        return CRNN(run.model, dim, generator)
    if run.family == "rrnn":
        return RRNN(run.model, dim, generator)
    if run.family == "css":
        spec = get_spec(run.dataset)
        return CSS(run.model, dim, spec.actions, PADDING[run.dataset], generator)
    if run.family == "merging":
        families = tuple(u.run.family for u in run.upstream)
        if families != run.model.inputs:
            raise ValueError(f"{run.label()}: merges {', '.join(run.model.inputs)} models; its "
                             f"upstream runs are {', '.join(families) or 'none'}")
        # the predictions are merged in normalized space: same data, same statistics, same horizon
        same = ("dataset", "action", "t_out", "stats", "holdout", "train_rates")
        for u in run.upstream:
            if differ := [f for f in same if getattr(u.run, f) != getattr(run, f)]:
                raise ValueError(f"{run.label()}: upstream run {u.run.label()} differs in "
                                 f"{', '.join(differ)}")
        upstream = tuple(forecast(load_snapshot(u.run, data_id, u.iteration, device, cache))
                         for u in run.upstream)
        return Merging(run.model, run.t_out, dim, generator, upstream)
    raise ValueError(f"unknown model family {run.family!r}")


def load_snapshot(run: RunConfig, data_id: str, iteration: int, device: str = "cpu",
                  cache: Path | None = None) -> nn.Module:
    """``run``'s model at ``iteration`` (its snapshot must exist), in inference mode."""
    path = snapshot_path(run, data_id, iteration, cache)
    if not path.is_file():
        raise DataError(f"{path}: no snapshot of {run.label()} at iteration {iteration}; "
                        "train it first (python -m skelrepro train ...)")
    model = build(run, data_id, device=device, cache=cache)
    model.load_state_dict(torch.load(path, map_location=device)["state"])
    return model.to(device).eval()


def forecast(model: nn.Module):
    """observed (B, S, D) -> predicted (B, T, D), normalized tensors, no gradient, no dropout."""
    model.eval()

    @torch.no_grad()
    def f(observed: torch.Tensor, t_out: int) -> torch.Tensor:
        if isinstance(model, StackedSkelNet):
            return model.rollout(observed[None], t_out)[0]
        return model.predict(observed, t_out)
    return f


def predictor(model: nn.Module, device: str = "cpu"):
    """A trained model as an evaluation.Predictor (numpy in, numpy float64 out)."""
    f = forecast(model)

    def predict(observed: np.ndarray, t_out: int) -> np.ndarray:
        x = torch.as_tensor(observed, dtype=torch.float32, device=device)
        return f(x, t_out).double().cpu().numpy()
    return predict
