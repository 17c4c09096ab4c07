"""The models opened up, for reading: parameters per part by formula beside the counted
ones, and the shape of every tensor one step passes through."""
from __future__ import annotations

import pandas as pd
import torch
import torch.nn.functional as F
from torch.overrides import TorchFunctionMode

from skelrepro.data.parts import get_partition
from skelrepro.models.crnn import CRNN
from skelrepro.models.merging import Merging
from skelrepro.models.skelnet import VARIANTS, StackedSkelNet


def skelnet_parameters(variant: str, dataset: str) -> pd.DataFrame:
    """Per branch: its input dims d_g and the three layers' weights and biases by formula,
    d_g h1 + h1 + h1 h2 + h2 + h2 h3 + h3; then the shared layer (G h3 + P) D + D (P: the
    long prior's features); and the total, beside the model's own count."""
    config = VARIANTS[variant]
    part = get_partition(dataset, config.partition)
    h1, h2, h3 = config.branch_dims
    rows = [{"part": name.replace("_", " "), "input dims": len(dims),
             "parameters": len(dims) * h1 + h1 + h1 * h2 + h2 + h2 * h3 + h3}
            for name, dims in zip(part.names, part.groups)]
    prior = 0
    if config.long_prior:
        p1, p2, p3 = config.prior_dims
        s = config.long_prior * part.dim
        prior = p3
        rows.append({"part": f"long prior (last {config.long_prior} frames)", "input dims": s,
                     "parameters": s * p1 + p1 + p1 * p2 + p2 + p2 * p3 + p3})
    features = len(part.groups) * h3 + prior
    rows.append({"part": "shared layer", "input dims": features,
                 "parameters": features * part.dim + part.dim})
    table = pd.DataFrame(rows)
    model = StackedSkelNet(config, dataset, 1, [torch.Generator().manual_seed(0)])
    total = pd.DataFrame([{"part": "total (formula)", "input dims": part.dim,
                           "parameters": int(table["parameters"].sum())},
                          {"part": "total (counted in the model)", "input dims": part.dim,
                           "parameters": model.n_parameters()}])
    return pd.concat([table, total], ignore_index=True)


def skelnet_shapes(model: StackedSkelNet, observed: torch.Tensor) -> pd.DataFrame:
    """Every layer call of one predicted frame, in order, with its output's shape (K
    stacked models first, then branches G folded into it where the branches run as one
    batched matmul), from a real forward pass of ``observed`` (K, B, S, D)."""
    calls = []
    real = model._fc

    def recording(x, name):
        out = real(x, name)
        calls.append({"layer": name, "input": tuple(x.shape), "output": tuple(out.shape)})
        return out
    model._fc = recording
    try:
        with torch.no_grad():
            pred = model.rollout(observed, 1)
    finally:
        del model._fc  # back to the class's method
    calls.insert(0, {"layer": "observed", "input": tuple(observed.shape), "output": tuple(observed.shape)})
    calls.append({"layer": "prediction (+ x)", "input": tuple(pred.shape), "output": tuple(pred.shape)})
    return pd.DataFrame(calls)


PRODUCTS = (torch.matmul, torch.Tensor.matmul, torch.Tensor.__matmul__, torch.mm, torch.addmm, torch.bmm,
            torch.baddbmm, F.linear)


def product_shapes(model: torch.nn.Module, step) -> pd.DataFrame:
    """Every matrix product a call of ``step()`` makes, in order: the weight it multiplies
    by (named as in the model's parameters), its input's shape and its output's, from a
    real forward pass (no gradient)."""
    names = {id(p): n for n, p in model.named_parameters()}
    rows = []

    class Recording(TorchFunctionMode):
        def __torch_function__(self, func, types, args=(), kwargs=None):
            out = func(*args, **(kwargs or {}))
            if func in PRODUCTS:
                tensors = [a for a in args if isinstance(a, torch.Tensor)]
                params = [a for a in tensors if id(a) in names]  # the weight, and a bias beside it
                weight = names[id(max(params, key=torch.Tensor.numel))] if params else ""
                data = next(a for a in tensors if id(a) not in names)
                rows.append({"weight": weight, "input": tuple(data.shape), "output": tuple(out.shape)})
            return out
    with torch.no_grad(), Recording():
        step()
    return pd.DataFrame(rows)


def crnn_parameters(config, dim: int) -> pd.DataFrame:
    """The C-RNN by layer: the GRU's two gates (D + H) 2H + 2H and its candidate
    (D + H) H + H, the projection H P + P, the hidden layer P F + F and the output layer
    F D + D; and the total beside the model's own count."""
    H, P, F = config.hidden, config.projection, config.fc
    rows = [("GRU gates z, r", (dim + H) * 2 * H + 2 * H), ("GRU candidate", (dim + H) * H + H),
            ("projection", H * P + P), ("hidden layer (LReLU, dropout)", P * F + F),
            ("output layer (+ x)", F * dim + dim)]
    model = CRNN(config, dim, torch.Generator().manual_seed(0))
    rows += [("total (formula)", sum(n for _, n in rows)),
             ("total (counted in the model)", sum(p.numel() for p in model.parameters()))]
    return pd.DataFrame(rows, columns=["layer", "parameters"])


def merging_parameters(config, t_out: int, dim: int) -> pd.DataFrame:
    """The Merging network by layer: the weights (w_s, w_t), then each layer of the MLP on
    the flattened (T D) prediction, a b + b; and the total beside the model's count."""
    sizes = (t_out * dim, *config.widths, t_out * dim)
    rows = [("merge weights w", len(config.inputs))]
    rows += [(f"layer {i + 1}: {a} -> {b}", a * b + b) for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:]))]
    model = Merging(config, t_out, dim, torch.Generator().manual_seed(0), ())
    rows += [("total (formula)", sum(n for _, n in rows)),
             ("total (counted in the model)", sum(p.numel() for p in model.parameters()))]
    return pd.DataFrame(rows, columns=["layer", "parameters"])
