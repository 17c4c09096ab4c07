"""Notebook 04: Skel-TNet, the C-RNN and the Merging network."""
from __future__ import annotations

import dataclasses

import torch

from skelrepro.models import anatomy
from skelrepro.models.crnn import CRNN, VARIANTS
from skelrepro.models.merging import VARIANTS as MERGING
from skelrepro.models.merging import Merging


def frame_products(hidden: int = 1024, batch: int = 16, dim: int = 54) -> dict[str, float]:
    """Exercise 4.1: the multiply-adds of one predicted C-RNN frame, from the products a real
    forward pass makes (each one input rows x its in x its out), and the GRU's share (the
    gates' and the candidate's products: (D + H) 3H of the (D + H) 3H + H P + P F + F D)."""
    model = CRNN(dataclasses.replace(VARIANTS["crnn"], hidden=hidden), dim,
                 torch.Generator().manual_seed(0)).eval()
    trace = anatomy.product_shapes(model, lambda: model.predict(torch.zeros(batch, 10, dim), 1))
    macs = {row.weight: row.input[0] * row.input[1] * row.output[1] for row in trace.itertuples()}
    total = sum(macs.values())
    return {"multiply-adds": total, "GRU share": (macs["w_g"] + macs["w_c"]) / total}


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
