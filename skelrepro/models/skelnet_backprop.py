"""SkelNet's training step written out by hand: forward, backward through time, gradients.

Autograd is exact but slow here: a 25-step rollout of small matmuls spends much of its time
in graph bookkeeping, per-step dropout draws and weight gradients accumulated step by step.
This module computes the same loss and the same gradients (``tests/test_skelnet.py`` checks
them against autograd in float64) by

- keeping every layer's output in a buffer laid out (models, steps, batch, units), written in
  place by the step that makes it, so nothing is concatenated afterwards;
- carrying only the input gradient from step to step, backwards in time, and computing each
  weight gradient once, as one matmul over all T * B rows at the end;
- taking the dropout masks of the whole rollout from one bulk draw per model
  (:meth:`StackedSkelNet.draw_dropout`, the same masks the autograd path can be given);
- multiplying by transposed weights copied once per step call (a transposed *view* halves
  the matmul speed on this CPU), and avoiding ``where``/boolean masks, which are slow here:
  the LReLU backward reads the sign of the layer's (dropped-out) output.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from skelrepro.models.family import LRELU_SLOPE

_PRIOR = ("p1", "p2", "p3")


def _forward_act(activation: str, z: torch.Tensor, keep: torch.Tensor | None,
                 out: torch.Tensor) -> torch.Tensor | None:
    """out = act(z) * keep; returns what the backward needs besides ``out`` (tanh: tanh(z))."""
    if activation == "lrelu":
        a = F.leaky_relu(z, LRELU_SLOPE)
    elif activation == "tanh":
        a = torch.tanh(z)
    elif activation == "identity":
        a = z
    else:
        raise ValueError(f"unknown activation {activation!r}")
    if keep is None:
        out.copy_(a)
    else:
        torch.mul(a, keep, out=out)
    return a if activation == "tanh" else None


def _backward_act(activation: str, g: torch.Tensor, keep: torch.Tensor | None,
                  out_value: torch.Tensor, aux: torch.Tensor | None, out: torch.Tensor) -> None:
    """out = dL/dz from g = dL/d(act(z) * keep)."""
    if keep is not None:
        g = g * keep
    if activation == "lrelu":  # sign(out_value) = sign(z) wherever keep > 0; elsewhere g = 0
        torch.ops.aten.leaky_relu_backward.grad_input(g, out_value, LRELU_SLOPE, True,
                                                      grad_input=out)
    elif activation == "tanh":
        torch.ops.aten.tanh_backward.grad_input(g, aux, grad_input=out)
    else:
        out.copy_(g)


@torch.no_grad()
def loss_and_grad(model: nn.Module, observed: torch.Tensor, target: torch.Tensor,
                  l2: float, dropout: dict | None) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-model (loss, mse) of one training rollout, with every parameter's ``.grad`` set.

    loss = MSE(rollout, target) + l2 * sum(0.5 * ||v||^2) (docs/protocol.md#skelnet);
    observed (K, B, 50, dim), target (K, B, T, dim); ``dropout`` from ``model.draw_dropout``
    (None: no dropout).
    """
    cfg, act = model.config, model.config.activation
    k, b, t_out, dim = target.shape
    g, (h1, h2, h3), s = model.groups, cfg.branch_dims, cfg.long_prior
    s0 = max(s, 1)  # observed frames kept in front of the outputs
    new = lambda *shape: observed.new_empty(shape)  # noqa: E731
    keep = (lambda name, t: dropout[name][t]) if dropout else (lambda name, t: None)
    w = {n: getattr(model, "w" + n).detach() for n in ("1", "2", "3", "s") + (_PRIOR if s else ())}
    bias = {n: getattr(model, "b" + n).detach() for n in w}
    wt = {n: v.transpose(1, 2).contiguous() for n, v in w.items()}

    # forward: frames[:, s0 - 1] is the seed, frames[:, s0 + t] the output of step t
    frames = new(k, s0 + t_out, b, dim)
    frames[:, :s0] = observed[:, :, -s0:].transpose(1, 2)
    out = {"1": new(k * g, t_out, b, h1), "2": new(k * g, t_out, b, h2),
           "s": new(k, t_out, b, dim)}  # each layer's output after activation and dropout
    feat = new(k, t_out, b, g * h3 + (cfg.prior_dims[2] if s else 0))  # shared layer's input
    if s:
        out["p1"], out["p2"] = new(k, t_out, b, cfg.prior_dims[0]), new(k, t_out, b, cfg.prior_dims[1])
        prior_in = new(k, t_out, b, s * dim)
    aux: dict[str, list] = {n: [None] * t_out for n in w}
    branch3 = lambda buf, t: buf[:, t, :, : g * h3].view(k, b, g, h3).transpose(1, 2)  # noqa: E731
    for t in range(t_out):
        x = frames[:, s0 - 1 + t]
        z = torch.bmm(x, w["1"]).add_(bias["1"]).view(k, b, g, h1).transpose(1, 2)
        aux["1"][t] = _forward_act(act, z, keep("1", t), out["1"][:, t].view(k, g, b, h1))
        z = torch.bmm(out["1"][:, t], w["2"]).add_(bias["2"]).view(k, g, b, h2)
        aux["2"][t] = _forward_act(act, z, keep("2", t), out["2"][:, t].view(k, g, b, h2))
        z = torch.bmm(out["2"][:, t], w["3"]).add_(bias["3"]).view(k, g, b, h3)
        aux["3"][t] = _forward_act(act, z, keep("3", t), branch3(feat, t))
        if s:
            prior_in[:, t].view(k, b, s, dim).copy_(frames[:, t : t + s].transpose(1, 2))
            p = prior_in[:, t]
            for name, dst in zip(_PRIOR, (out["p1"][:, t], out["p2"][:, t], feat[:, t, :, g * h3:])):
                z = torch.bmm(p, w[name]).add_(bias[name])
                aux[name][t] = _forward_act(act, z, keep(name, t), dst)
                p = dst
        y = torch.bmm(feat[:, t], w["s"]).add_(bias["s"])
        if cfg.final_act:
            aux["s"][t] = _forward_act(act, y, keep("s", t), out["s"][:, t])
            y = out["s"][:, t]
        if cfg.residual:
            torch.add(x, y, out=frames[:, s0 + t])
        else:
            frames[:, s0 + t] = y

    diff = frames[:, s0:] - target.transpose(1, 2)
    mse = diff.pow(2).mean(dim=(1, 2, 3))
    loss = mse + l2 * 0.5 * model.per_model_sq_norm().detach()

    # backward through time: gframes[:, s0 + t] is complete when step t is visited
    gframes = torch.zeros_like(frames)
    gframes[:, s0:] = diff * (2.0 / (b * t_out * dim))
    ga = {"1": new(k, t_out, b, g * h1), "2": new(k * g, t_out, b, h2),
          "3": new(k * g, t_out, b, h3), "s": new(k, t_out, b, dim)}  # dL/d(pre-activation)
    if s:
        ga.update({name: new(k, t_out, b, width) for name, width in zip(_PRIOR, cfg.prior_dims)})
    for t in reversed(range(t_out)):
        gy = gframes[:, s0 + t]
        if cfg.final_act:
            _backward_act(act, gy, keep("s", t), out["s"][:, t], aux["s"][t], ga["s"][:, t])
        else:
            ga["s"][:, t] = gy
        gfeat = torch.bmm(ga["s"][:, t], wt["s"])
        _backward_act(act, gfeat[..., : g * h3].view(k, b, g, h3).transpose(1, 2), keep("3", t),
                      branch3(feat, t), aux["3"][t], ga["3"][:, t].view(k, g, b, h3))
        _backward_act(act, torch.bmm(ga["3"][:, t], wt["3"]).view(k, g, b, h2), keep("2", t),
                      out["2"][:, t].view(k, g, b, h2), aux["2"][t], ga["2"][:, t].view(k, g, b, h2))
        _backward_act(act, torch.bmm(ga["2"][:, t], wt["2"]).view(k, g, b, h1), keep("1", t),
                      out["1"][:, t].view(k, g, b, h1), aux["1"][t],
                      ga["1"][:, t].view(k, b, g, h1).transpose(1, 2))
        gx = torch.bmm(ga["1"][:, t], wt["1"])
        if cfg.residual:
            gx.add_(gy)
        gframes[:, s0 - 1 + t] += gx  # step t's input is step t-1's output (or the seed)
        if s:
            gp = gfeat[..., g * h3:]
            values = (feat[:, t, :, g * h3:], out["p2"][:, t], out["p1"][:, t])
            for name, value in zip(reversed(_PRIOR), values):
                _backward_act(act, gp, keep(name, t), value, aux[name][t], ga[name][:, t])
                gp = torch.bmm(ga[name][:, t], wt[name])
            gframes[:, t : t + s] += gp.view(k, b, s, dim).transpose(1, 2)

    # weight gradients: one matmul per weight over all T * B rows
    inputs = {"1": frames[:, s0 - 1 : s0 - 1 + t_out], "2": out["1"], "3": out["2"], "s": feat}
    if s:
        inputs.update({"p1": prior_in, "p2": out["p1"], "p3": out["p2"]})
    for name in w:
        xs = inputs[name].reshape(inputs[name].shape[0], t_out * b, -1)
        gs = ga[name].reshape(ga[name].shape[0], t_out * b, -1)
        gw = torch.bmm(xs.transpose(1, 2), gs)
        if name == "1":
            gw.mul_(model.mask1)
        getattr(model, "w" + name).grad = gw.add_(w[name], alpha=l2)
        getattr(model, "b" + name).grad = gs.sum(dim=1, keepdim=True).add_(bias[name], alpha=l2)
    return loss.detach(), mse.detach()
