"""Notebook 02: SkelNet."""
from __future__ import annotations

import torch

from skelrepro.data.parts import get_partition
from skelrepro.models.anatomy import skelnet_parameters
from skelrepro.models.skelnet import VARIANTS, StackedSkelNet


def residual_at_init(dataset: str = "h36m", seed: int = 0) -> dict[str, float]:
    """Exercise 2.1: the untrained SkelNet and the same network without its residual
    connection, one random window: how far is each first predicted frame from the last
    observed one? With "+ x" the net starts out as zero-velocity; without it, it must learn
    the pose itself."""
    out = {}
    observed = torch.randn(1, 4, 50, StackedSkelNet(VARIANTS["skelnet"], dataset, 1,
                                                    [torch.Generator().manual_seed(seed)]).dim,
                           generator=torch.Generator().manual_seed(seed + 1))
    for variant in ("skelnet", "no_residual"):
        model = StackedSkelNet(VARIANTS[variant], dataset, 1, [torch.Generator().manual_seed(seed)]).eval()
        with torch.no_grad():
            first = model.rollout(observed, 1)[0, :, 0]
        out[variant] = float((first - observed[0, :, -1]).norm(dim=-1).mean())
    return out


def paper_width_parameters(dataset: str = "h36m") -> tuple[int, int]:
    """Exercise 2.2: the paper's text gives the branches widths 64-128-64; count that
    SkelNet's parameters by the formula, d_g h1 + h1 + h1 h2 + h2 + h2 h3 + h3 per branch
    and (G h3) D + D for the shared layer; and the model's own count."""
    part = get_partition(dataset, "five")
    h1, h2, h3 = 64, 128, 64
    branches = sum(len(d) * h1 + h1 + h1 * h2 + h2 + h2 * h3 + h3 for d in part.groups)
    shared = len(part.groups) * h3 * part.dim + part.dim
    counted = skelnet_parameters("paper_widths", dataset).iloc[-1]["parameters"]
    return branches + shared, int(counted)
