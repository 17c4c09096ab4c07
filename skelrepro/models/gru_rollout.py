"""A TensorFlow-style GRU rolled out with a residual decoder, and its backward written by hand.

Both recurrent families here are this one computation: the C-RNN (its teacher-forced and
free-running passes) and RRNN (an encoder over the observed frames, then a free-running
decoder with the same weights). Per step t and row,

    x_t = inputs[:, t] while t < given (the row's ground truth), else the row's output t - 1
    h_t = GRU(x_t, h_{t-1})                    (TF's GRUCell, zero initial state)
    out_t = x_t + MLP(h_t)                     (dense layers; LReLU and dropout where set)

With autograd, one small matmul per step and weight reads the weights again and again, and
each weight gradient is accumulated step by step: the 1024-unit GRU is bound by reading its
weights. Here

- rows of different kinds (the C-RNN's two passes) run in lockstep as one batch, so each
  step reads the weights once;
- every activation is written in place into a buffer laid out (steps, rows, units), and
  ``[x; h]`` is one buffer row per step (one matmul, no concatenation);
- only the gradients of the state and of the fed-back pose travel backwards in time; each
  weight gradient is one matmul over all steps' rows at the end;
- the backward multiplies by transposed weights copied once (a transposed view is slower);
- with ``bf16``, every matmul reads bfloat16 copies of the weights (cast once per call) and
  its input cast to bfloat16, accumulating in fp32 (AMX on CPUs that have it); the state,
  the element-wise work, the gradients and the master weights stay fp32. Off by default: a
  family uses it only where a measured comparison says its tables do not move.

``tests/test_crnn.py`` and ``tests/test_rrnn.py`` check outputs and every gradient against
autograd (the models' reference rollouts) in float64. (One difference of no consequence:
where an LReLU input is exactly 0, its slope here is the mean of the two, not autograd's.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn


@dataclass(frozen=True)
class Layer:
    """One dense layer of the decoder: ``act(z W + b) * keep`` (keep: dropout masks)."""

    lrelu: float | None = None  # LReLU slope; None: linear
    dropout: bool = False  # multiply by the step's mask (``keep``)


def tf_gru_cell(x: torch.Tensor, h: torch.Tensor, w_g: torch.Tensor, b_g: torch.Tensor,
                w_c: torch.Tensor, b_c: torch.Tensor) -> torch.Tensor:
    """TensorFlow's GRUCell: kernels are (input + hidden, out), the gates' halves are (r, u).
    (torch.nn.GRU applies the reset gate after the candidate's matmul: another function.)"""
    r, u = torch.sigmoid(torch.cat([x, h], -1) @ w_g + b_g).chunk(2, dim=-1)
    c = torch.tanh(torch.cat([x, r * h], -1) @ w_c + b_c)
    return u * h + (1 - u) * c


def glorot(fan_in: int, fan_out: int, generator: torch.Generator | None) -> nn.Parameter:
    """TF's default kernel initializer: U(-a, a), a = sqrt(6 / (fan_in + fan_out)) (drawn in
    float64 so a seed gives the same weights on every machine)."""
    a = math.sqrt(6.0 / (fan_in + fan_out))
    w = torch.empty(fan_in, fan_out, dtype=torch.float64).uniform_(-a, a, generator=generator)
    return nn.Parameter(w.float())


class GRURollout(torch.autograd.Function):
    """(inputs, given, keep, layers, bf16, GRU weights, decoder weights) -> outputs (T, R, D).

    ``inputs`` (R, T, D): row r's input at step t < given[r] (a tuple of ints >= 1, not
    increasing over the rows); later inputs are the row's own outputs. ``keep`` (T, R, n)
    are the dropout masks of the layer with ``dropout`` (already divided by the keep
    probability), or None. ``layers`` describes the decoder, whose weights and biases follow
    the GRU's in ``params`` as (w_1, b_1, w_2, b_2, ...). Gradients flow to the weights only."""

    @staticmethod
    def forward(ctx, inputs, given, keep, layers, bf16, w_g, b_g, w_c, b_c, *params):
        R, T, D = inputs.shape
        affine = _affine(bf16)
        H = w_c.shape[1]
        new = lambda *shape: inputs.new_empty(shape)  # noqa: E731
        gx = new(T, R, D + H)  # [x_t; h_{t-1}]: the gates' input
        cx = new(T, R, D + H)  # [x_t; r * h_{t-1}]: the candidate's input
        gates, cand, hs, out = new(T, R, 2 * H), new(T, R, H), new(T, R, H), new(T, R, D)
        acts = [new(T, R, w.shape[1]) for w in params[0::2]]  # each layer's output
        if min(given) < 1 or list(given) != sorted(given, reverse=True):
            raise ValueError("every row needs its first input, rows sorted by given (descending)")
        n_given = [sum(g > t for g in given) for t in range(T)]  # rows fed the ground truth at t
        h = inputs.new_zeros(R, H)
        for t in range(T):
            x, g = gx[t, :, :D], n_given[t]
            x[:g] = inputs[:g, t]
            if g < R:
                x[g:] = out[t - 1, g:]
            gx[t, :, D:] = h
            torch.sigmoid(affine(b_g, gx[t], w_g), out=gates[t])
            r, u = gates[t, :, :H], gates[t, :, H:]
            cx[t, :, :D] = x
            torch.mul(r, h, out=cx[t, :, D:])
            torch.tanh(affine(b_c, cx[t], w_c), out=cand[t])
            c = cand[t]
            torch.addcmul(c, u, h - c, out=hs[t])  # u * h + (1 - u) * c
            h = z = hs[t]
            for layer, w, b, a in zip(layers, params[0::2], params[1::2], acts):
                z = affine(b, z, w)
                if layer.lrelu is not None:
                    z = F.leaky_relu(z, layer.lrelu)
                if layer.dropout:
                    z = z * keep[t]
                a[t] = z
            torch.add(z, x, out=out[t])
        ctx.layers, ctx.n_given, ctx.bf16 = layers, n_given, bf16
        ctx.save_for_backward(keep, w_g, w_c, gx, cx, gates, cand, hs, *params[0::2], *acts)
        return out

    @staticmethod
    def backward(ctx, d_out):
        layers, n_given = ctx.layers, ctx.n_given
        keep, w_g, w_c, gx, cx, gates, cand, hs, *rest = ctx.saved_tensors
        n = len(layers)
        weights, acts = rest[:n], rest[n:]
        T, R, D = d_out.shape
        H = w_c.shape[1]
        low = torch.bfloat16 if ctx.bf16 else d_out.dtype
        w_gT, w_cT = w_g.to(low).t().contiguous(), w_c.to(low).t().contiguous()
        wT = [w.to(low).t().contiguous() for w in weights]
        mm = _matmul(ctx.bf16)
        g_pre = [torch.empty_like(a) for a in acts]  # d loss / d each layer's pre-activation
        g_out, g_c, g_gates = torch.empty_like(d_out), torch.empty_like(cand), torch.empty_like(gates)
        carry_h, carry_x = d_out.new_zeros(R, H), d_out.new_zeros(R, D)
        for t in reversed(range(T)):
            g = g_out[t]
            torch.add(d_out[t], carry_x, out=g)  # out_t = x_t + MLP(h_t)
            for i in reversed(range(n)):
                layer, a = layers[i], acts[i][t]
                gi = g_pre[i][t]
                gi.copy_(g)
                if layer.dropout:
                    gi.mul_(keep[t])
                if layer.lrelu is not None:  # LReLU' from the output's sign (1 or the slope)
                    mid, half = (1 + layer.lrelu) / 2, (1 - layer.lrelu) / 2
                    gi.mul_(torch.sign(a).mul_(half).add_(mid))
                # (the state's gradient from the next step enters with the first layer's)
                if i:
                    g = mm(gi, wT[i])
                elif ctx.bf16:
                    g = mm(gi, wT[0]).add_(carry_h)
                else:
                    g = torch.addmm(carry_h, gi, wT[0])
            dh = g
            h_prev, c = gx[t, :, D:], cand[t]
            r, u = gates[t, :, :H], gates[t, :, H:]
            torch.mul(dh * (1 - u), 1 - c * c, out=g_c[t])  # h = u * h_prev + (1 - u) * c
            d_cx = mm(g_c[t], w_cT)
            g_gates[t, :, :H] = d_cx[:, D:] * h_prev * r * (1 - r)
            g_gates[t, :, H:] = dh * (h_prev - c) * u * (1 - u)
            d_gx = mm(g_gates[t], w_gT)
            carry_h = dh * u + d_cx[:, D:] * r + d_gx[:, D:]
            # rows whose input t was their own output t - 1 pass its gradient back
            carry_x = g_out[t] + d_cx[:, :D] + d_gx[:, :D]
            carry_x[:n_given[t]] = 0.0
        flat = lambda a: a.reshape(T * R, a.shape[-1])  # noqa: E731
        grads = []
        inputs = [hs, *acts[:-1]]
        for inp, g in ((gx, g_gates), (cx, g_c), *zip(inputs, g_pre)):
            grads += [mm(flat(inp).t(), flat(g)), flat(g).sum(0)]
        return (None, None, None, None, None, *grads)


def _affine(bf16: bool):
    """x @ w + b: fp32 addmm, or with bfloat16 operands (weights cast once per call)."""
    if not bf16:
        return torch.addmm
    low: dict[int, torch.Tensor] = {}

    def affine(b, x, w):
        if id(w) not in low:
            low[id(w)] = w.bfloat16()
        return torch.mm(x.bfloat16(), low[id(w)]).float().add_(b)
    return affine


def _matmul(bf16: bool):
    """a @ b (b already bfloat16 when ``bf16``), the product in fp32."""
    if not bf16:
        return torch.matmul
    return lambda a, b: torch.mm(a.bfloat16(), b.bfloat16()).float()
