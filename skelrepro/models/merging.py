"""The Merging network of Skel-TNet (PROTOCOL §7): one prediction from a frozen SkelNet's
(P_S) and a frozen C-RNN's (P_T) predictions of the same window.

    m   = w_s * P_S + w_t * P_T                    (two scalars, both 0.5 at the start)
    out = m + MLP(m flattened to T * D)            (T*D-256-128-64-128-256-T*D,
                                                    LeakyReLU(0.2) after every layer, the last too)

Weights and biases ~ U(-0.01, 0.01); Adam 1e-3 on the MLP and both scalars; no dropout, L2
or clipping; loss = MSE to the clean targets. The official code only handles H3.6M
short-term (540 = 10 x 54); the input size here is T * D, so long-term and CMU work too.

The official code feeds the predictions time-major, (T, B, D), and reshapes them to
(-1, T * D) without transposing, so each row it flattens holds T consecutive (time, sample)
slots and mixes samples of a batch. We flatten per sample; ``official_flatten`` reproduces
the code.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

LRELU_SLOPE = 0.2


@dataclass(frozen=True)
class MergingConfig:
    widths: tuple[int, ...] = (256, 128, 64, 128, 256)
    init: float = 0.01  # U(-init, init) for every weight and bias
    official_flatten: bool = False  # the code's time-major reshape (mixes samples)
    optimizer: str = "adam"
    lr: float = 1e-3  # hard-coded in the code; the paper's text says 0.01
    decay: float = 1.0  # no schedule
    decay_every: int = 1
    clip: float = math.inf  # no clipping


VARIANTS: dict[str, MergingConfig] = {
    "merging": MergingConfig(),
    "merging_official_flatten": MergingConfig(official_flatten=True),
    "merging_paper_lr": MergingConfig(lr=0.01),
}


class Merging(nn.Module):
    """Merges two (B, t_out, dim) predictions of the same windows."""

    def __init__(self, config: MergingConfig, t_out: int, dim: int,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.config, self.t_out, self.dim = config, t_out, dim
        self.w_s = nn.Parameter(torch.tensor(0.5))
        self.w_t = nn.Parameter(torch.tensor(0.5))
        sizes = (t_out * dim, *config.widths, t_out * dim)
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        with torch.no_grad():
            for p in self.layers.parameters():
                p.uniform_(-config.init, config.init, generator=generator)

    def _flatten(self, m: torch.Tensor) -> torch.Tensor:
        if self.config.official_flatten:
            return m.transpose(0, 1).reshape(-1, self.t_out * self.dim)
        return m.reshape(m.shape[0], -1)

    def _unflatten(self, y: torch.Tensor, batch: int) -> torch.Tensor:
        if self.config.official_flatten:
            return y.reshape(self.t_out, batch, self.dim).transpose(0, 1)
        return y.reshape(batch, self.t_out, self.dim)

    def forward(self, p_s: torch.Tensor, p_t: torch.Tensor) -> torch.Tensor:
        m = self.w_s * p_s + self.w_t * p_t
        y = self._flatten(m)
        for layer in self.layers:
            y = F.leaky_relu(layer(y), LRELU_SLOPE)
        return m + self._unflatten(y, m.shape[0])

    def loss(self, p_s: torch.Tensor, p_t: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        return F.mse_loss(self(p_s, p_t), target)

    def configure_optimizer(self) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LRScheduler]:
        c = self.config
        if c.optimizer != "adam":
            raise ValueError(f"unknown optimizer {c.optimizer!r}; the Merging network uses adam")
        opt = torch.optim.Adam(self.parameters(), lr=c.lr, betas=(0.9, 0.999), eps=1e-8)
        return opt, torch.optim.lr_scheduler.StepLR(opt, c.decay_every, c.decay)


def parameter_count(config: MergingConfig, t_out: int, dim: int) -> int:
    sizes = (t_out * dim, *config.widths, t_out * dim)
    return 2 + sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))
