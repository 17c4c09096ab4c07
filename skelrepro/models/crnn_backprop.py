"""The C-RNN's two training passes as one rollout with a hand-written backward.

The converging loss needs a teacher-forced and a free-running rollout of the same batch.
With autograd, one after the other, each of the T steps reads every GRU weight matrix twice
(once per pass) and again in the backward, and each weight gradient is accumulated step by
step: the 1024-unit layers are bound by reading their weights, not by arithmetic. Here

- the two passes run in lockstep as one batch (the teacher-forced rows first, then the
  free-running rows, which feed back their own output): each step reads the weights once;
- every activation is written in place into a buffer laid out (steps, rows, units), so the
  backward needs no concatenation, and ``[x; h]`` is one buffer row per step (one matmul);
- only the gradients of the state and of the fed-back pose travel backwards in time; each
  weight gradient is one matmul over all T * rows at the end;
- the backward multiplies by transposed weights copied once (a transposed view is slower).

:class:`LockstepRollout` computes exactly what :meth:`CRNN.rollout` computes given the same
dropout masks; ``tests/test_crnn.py`` checks outputs and every gradient against autograd in
float64.
"""
from __future__ import annotations

import torch

from .crnn import LRELU_SLOPE

# LReLU'(q) from the sign of the layer's (dropped-out) output: 1 if positive, the slope if
# negative (where dropout zeroed the unit, its mask zeroes the gradient anyway)
_MID, _HALF = (1 + LRELU_SLOPE) / 2, (1 - LRELU_SLOPE) / 2


class LockstepRollout(torch.autograd.Function):
    """(seed, forced inputs, dropout masks, weights) -> poses, (T, rows, D).

    Rows ``[0, F)`` are teacher-forced: input t is ``inputs[:, t]``. Rows ``[F, R)`` run
    free from ``free_seed``: input t > 0 is their own output t - 1. ``keep`` (T, R, fc) are
    the dropout masks already divided by the keep probability (ones for no dropout).
    Gradients flow to the weights only (the data are constants)."""

    @staticmethod
    def forward(ctx, inputs, free_seed, keep, w_g, b_g, w_c, b_c, w_p, b_p, w_1, b_1, w_2, b_2):
        n_forced, T, D = inputs.shape
        R, H = n_forced + free_seed.shape[0], w_c.shape[1]
        new = lambda *shape: inputs.new_empty(shape)  # noqa: E731
        gx = new(T, R, D + H)  # [x_t; h_{t-1}]: the gates' input
        cx = new(T, R, D + H)  # [x_t; r * h_{t-1}]: the candidate's input
        gates, cand, hs = new(T, R, 2 * H), new(T, R, H), new(T, R, H)
        ys, zs, out = new(T, R, w_p.shape[1]), new(T, R, w_1.shape[1]), new(T, R, D)
        h = inputs.new_zeros(R, H)
        for t in range(T):
            x = gx[t, :, :D]
            x[:n_forced] = inputs[:, t]
            x[n_forced:] = free_seed if t == 0 else out[t - 1, n_forced:]
            gx[t, :, D:] = h
            torch.sigmoid(torch.addmm(b_g, gx[t], w_g), out=gates[t])
            r, u = gates[t, :, :H], gates[t, :, H:]
            cx[t, :, :D] = x
            torch.mul(r, h, out=cx[t, :, D:])
            torch.tanh(torch.addmm(b_c, cx[t], w_c), out=cand[t])
            c = cand[t]
            torch.addcmul(c, u, h - c, out=hs[t])  # u * h + (1 - u) * c
            h = hs[t]
            torch.addmm(b_p, h, w_p, out=ys[t])
            torch.mul(torch.nn.functional.leaky_relu(torch.addmm(b_1, ys[t], w_1), LRELU_SLOPE),
                      keep[t], out=zs[t])
            torch.add(torch.addmm(b_2, zs[t], w_2), x, out=out[t])
        ctx.n_forced = n_forced
        ctx.save_for_backward(keep, w_g, w_c, w_p, w_1, w_2, gx, cx, gates, cand, hs, ys, zs)
        return out

    @staticmethod
    def backward(ctx, d_out):
        keep, w_g, w_c, w_p, w_1, w_2, gx, cx, gates, cand, hs, ys, zs = ctx.saved_tensors
        n_forced = ctx.n_forced
        T, R, D = d_out.shape
        H = w_c.shape[1]
        w_gT, w_cT, w_pT, w_1T, w_2T = (w.t().contiguous() for w in (w_g, w_c, w_p, w_1, w_2))
        g_out, g_z, g_y = torch.empty_like(d_out), torch.empty_like(zs), torch.empty_like(ys)
        g_c, g_gates = torch.empty_like(cand), torch.empty_like(gates)
        carry_h = d_out.new_zeros(R, H)
        carry_x = d_out.new_zeros(R - n_forced, D)  # into the free rows' output t - 1
        for t in reversed(range(T)):
            g = g_out[t]
            g.copy_(d_out[t])
            g[n_forced:] += carry_x
            # pose = x + z W_2 + b_2; z = LReLU(q) * keep
            torch.mul(g @ w_2T, keep[t], out=g_z[t])
            g_z[t].mul_(torch.sign(zs[t]).mul_(_HALF).add_(_MID))
            torch.mm(g_z[t], w_1T, out=g_y[t])
            dh = torch.addmm(carry_h, g_y[t], w_pT)
            # h = u * h_prev + (1 - u) * c
            h_prev, c = gx[t, :, D:], cand[t]
            r, u = gates[t, :, :H], gates[t, :, H:]
            torch.mul(dh * (1 - u), 1 - c * c, out=g_c[t])
            d_cx = g_c[t] @ w_cT
            g_gates[t, :, :H] = d_cx[:, D:] * h_prev * r * (1 - r)
            g_gates[t, :, H:] = dh * (h_prev - c) * u * (1 - u)
            d_gx = g_gates[t] @ w_gT
            carry_h = dh * u + d_cx[:, D:] * r + d_gx[:, D:]
            # the free rows' input t is their output t - 1 (at t = 0 the seed, a constant)
            carry_x = (g[n_forced:] + d_cx[n_forced:, :D] + d_gx[n_forced:, :D])
        flat = lambda a: a.reshape(T * R, a.shape[-1])  # noqa: E731
        grads = []
        for inp, g in ((gx, g_gates), (cx, g_c), (hs, g_y), (ys, g_z), (zs, g_out)):
            grads += [flat(inp).t() @ flat(g), flat(g).sum(0)]
        return (None, None, None, *grads)
