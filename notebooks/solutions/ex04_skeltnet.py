"""Notebook 04: Skel-TNet, the C-RNN and the Merging network."""
from __future__ import annotations

import torch

from skelrepro.models.crnn import CRNN, VARIANTS, parameter_count
from skelrepro.models.merging import VARIANTS as MERGING
from skelrepro.models.merging import Merging


def crnn_parameters(dim: int = 54) -> tuple[int, int, dict[str, int]]:
    """Exercise 4.1: the C-RNN's parameters by formula, layer by layer: the GRU's gates
    (D + H) 2H + 2H and candidate (D + H) H + H, the projection H P + P, the hidden layer
    P F + F and the output F D + D; their total beside the built model's count."""
    c = VARIANTS["crnn"]
    H, P, F = c.hidden, c.projection, c.fc
    layers = {"GRU gates": (dim + H) * 2 * H + 2 * H, "GRU candidate": (dim + H) * H + H,
              "projection": H * P + P, "hidden layer": P * F + F, "output": F * dim + dim}
    formula = sum(layers.values())
    assert formula == parameter_count(c, dim)
    model = CRNN(c, dim, torch.Generator().manual_seed(0))
    return formula, sum(p.numel() for p in model.parameters()), layers


def merge_by_averaging(t_out: int = 10, dim: int = 54) -> float:
    """Exercise 4.2: "w/o M" merges by plain averaging. A Merging network whose learned
    weights are (0.5, 0.5) and whose residual MLP outputs zero is exactly that average:
    build one, zero its last layer, and measure how far it is from 0.5 (P_S + P_T)."""
    a = lambda observed, t: observed[:, -1:].repeat(1, t, 1)  # noqa: E731  two stand-in predictors
    b = lambda observed, t: observed[:, -1:].repeat(1, t, 1) * 0.9  # noqa: E731
    model = Merging(MERGING["merging"], t_out, dim, torch.Generator().manual_seed(0), (a, b))
    with torch.no_grad():
        model.weights.fill_(0.5)
        model.layers[-1].weight.zero_()
        model.layers[-1].bias.zero_()
        observed = torch.randn(3, 10, dim, generator=torch.Generator().manual_seed(1))
        merged = model.predict(observed, t_out)
    return float((merged - 0.5 * (a(observed, t_out) + b(observed, t_out))).abs().max())
