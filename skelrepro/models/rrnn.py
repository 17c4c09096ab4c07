"""RRNN, the residual GRU sequence-to-sequence baseline of Martinez et al. (2017), as their
official TensorFlow code builds it (docs/protocol.md#rrnn).

One GRU cell of 1024 units is shared by the encoder and the decoder ("tied"). The encoder
reads the first 49 observed frames; the decoder starts from its state, is fed the last
observed frame, and then its own outputs, in training as in test ("sampling-based loss").
Each output is the input plus a linear projection of the state (``--residual_velocities``):

    h_t = GRU(x_t, h_{t-1}),   x_{t+1} = x_t + W_o h_t + b_o      (W_o, b_o ~ U(-0.04, 0.04))

That is one rollout of 49 + T steps whose first 50 inputs are the observed frames
(gru_rollout.py). "Residual (SA)", one model per action, is the default; its input carries
the one-hot action code of size 1 (a constant 1 column: the code omits it only with
``--omit_one_hot``), which the loss includes. SGD 0.005 (x0.95 every 10,000 steps), clip 5,
batch 16, 100,000 iterations.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from skelrepro.models.family import CurveRun, Family, Forecaster, ModelConfig, dims
from skelrepro.models.gru_rollout import GRURollout, Layer, glorot, tf_gru_cell

ITERATIONS = 100_000  # the official driver's default
DECODER = (Layer(),)  # the linear output projection


@dataclass(frozen=True)
class RRNNConfig(ModelConfig):
    observed: int = 50  # frames of a training window before the targets (encoder 49 + seed)
    hidden: int = 1024
    one_hot: int = 1  # width of the action code appended to the pose (SA: 1; 0: omitted)
    init: float = 0.04  # U(-init, init) for the output projection
    optimizer: str = "sgd"
    lr: float = 0.005
    decay: float = 0.95
    decay_every: int = 10_000
    clip: float = 5.0
    bf16: bool = False  # training matmuls in bfloat16 (gru_rollout.py; ours, not the official)
    KEYED_WHEN_SET = ("bf16",)


VARIANTS: dict[str, RRNNConfig] = {
    "rrnn": RRNNConfig(),  # Residual (SA)
    "rrnn_no_one_hot": RRNNConfig(one_hot=0),  # --omit_one_hot
    "rrnn_bf16": RRNNConfig(bf16=True),  # the same RRNN, its training matmuls in bfloat16
}


class RRNN(Forecaster):
    """RRNN on ``dim`` normalized pose dims plus the action code."""

    def __init__(self, config: RRNNConfig, dim: int, generator: torch.Generator | None = None):
        super().__init__()
        self.config, self.dim = config, dim
        D, H = dim + config.one_hot, config.hidden
        self.w_g = glorot(D + H, 2 * H, generator)
        self.b_g = nn.Parameter(torch.ones(2 * H))
        self.w_c = glorot(D + H, H, generator)
        self.b_c = nn.Parameter(torch.zeros(H))
        a = config.init
        self.w_o = nn.Parameter(torch.empty(H, D, dtype=torch.float64).uniform_(-a, a, generator=generator).float())
        self.b_o = nn.Parameter(torch.empty(D, dtype=torch.float64).uniform_(-a, a, generator=generator).float())

    def _with_code(self, frames: torch.Tensor) -> torch.Tensor:
        code = frames.new_ones(frames.shape[:-1] + (self.config.one_hot,))
        return torch.cat([frames, code], -1)

    def rollout(self, frames: torch.Tensor, t_out: int) -> torch.Tensor:
        """Observed frames (B, S, dim) -> (B, t_out, dim + one_hot), step by step (autograd;
        the reference the training rollout is tested against)."""
        x_all = self._with_code(frames)
        h = x_all.new_zeros(len(frames), self.config.hidden)
        for t in range(x_all.shape[1] - 1):  # the encoder: every observed frame but the last
            h = tf_gru_cell(x_all[:, t], h, self.w_g, self.b_g, self.w_c, self.b_c)
        x, outs = x_all[:, -1], []
        for _ in range(t_out):
            h = tf_gru_cell(x, h, self.w_g, self.b_g, self.w_c, self.b_c)
            x = x + h @ self.w_o + self.b_o
            outs.append(x)
        return torch.stack(outs, dim=1)

    def predict(self, observed: torch.Tensor, t_out: int) -> torch.Tensor:
        return self.rollout(observed, t_out)[..., : self.dim]

    def loss(self, window: torch.Tensor, t_out: int, generator: torch.Generator | None = None,
             hand_written: bool = True) -> torch.Tensor:
        """MSE of the free-running prediction of the last ``t_out`` frames of (B, S + t_out,
        dim) windows, the action code included (no dropout: ``generator`` is unused)."""
        target = self._with_code(window[:, -t_out:])
        if not hand_written:
            return F.mse_loss(self.rollout(window[:, :-t_out], t_out), target)
        inputs = self._with_code(window[:, :-1])  # the observed frames, then anything
        s = window.shape[1] - t_out
        out = GRURollout.apply(inputs, (s,) * len(window), None, DECODER, self.config.bf16,
                               self.w_g, self.b_g, self.w_c, self.b_c, self.w_o, self.b_o)
        return F.mse_loss(out[-t_out:].transpose(0, 1), target)

    def configure_optimizer(self) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LRScheduler]:
        c = self.config
        if c.optimizer != "sgd":
            raise ValueError(f"unknown optimizer {c.optimizer!r}; RRNN uses sgd")
        opt = torch.optim.SGD(self.parameters(), lr=c.lr)
        return opt, torch.optim.lr_scheduler.StepLR(opt, c.decay_every, c.decay)


def parameter_count(config: RRNNConfig, dim: int) -> int:
    D, H = dim + config.one_hot, config.hidden
    return (D + H) * 3 * H + 3 * H + H * D + D


FAMILY = Family("rrnn", "RRNN", VARIANTS, official_iterations=ITERATIONS,
                curve=CurveRun("08", "h36m", "walking", 10), exports=True, baseline=True,
                build=lambda b: RRNN(b.config, dims(b.dataset), b.generator))
