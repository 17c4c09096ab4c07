"""The Merging network of Skel-TNet (docs/protocol.md#the-merging-network): one prediction from a frozen SkelNet's
(P_S) and a frozen C-RNN's (P_T) predictions of the same window.

    m   = w_s * P_S + w_t * P_T                    (two scalars, both 0.5 at the start)
    out = m + MLP(m flattened to T * D)            (T*D-256-128-64-128-256-T*D,
                                                    LeakyReLU(0.2) after every layer, the last too)

The two upstream models are frozen and run in inference mode on every training batch, as in
the official code: a batch is 16 windows of 10 observed frames and T targets (the SkelNet
sampler's S = 10 there), both models predict from the same observed frames, the target is
the clean continuation. Table 6's "w/o T" and "w/o S" rows merge one upstream model only
(one scalar, which starts at 1 so that the merge starts as that model's prediction: ours,
the paper does not say).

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
from typing import Callable

import torch
import torch.nn.functional as F
from torch import nn

from skelrepro.models.family import LRELU_SLOPE, Family, Forecaster, ModelConfig, dims

ITERATIONS = 1_500  # the official README's command (its flag's default is 50,000)


@dataclass(frozen=True)
class MergingConfig(ModelConfig):
    inputs: tuple[str, ...] = ("skelnet", "crnn")  # the upstream families, in order (P_S, P_T)
    observed: int = 10  # observed frames of a training window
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
    "merging_without_t": MergingConfig(inputs=("skelnet",)),  # Table 6: SkelNet only
    "merging_without_s": MergingConfig(inputs=("crnn",)),  # Table 6: C-RNN only
}

# a frozen upstream model's forecast: observed frames (B, S, D) -> (B, T, D), normalized
Forecast = Callable[[torch.Tensor, int], torch.Tensor]


class Merging(Forecaster):
    """Merges the (B, t_out, dim) predictions of its upstream models of the same windows.
    ``upstream`` (one per ``config.inputs``) is needed to train and predict from observed
    frames; the merge itself (``forward``) takes the predictions."""

    def __init__(self, config: MergingConfig, t_out: int, dim: int,
                 generator: torch.Generator | None = None, upstream: tuple[Forecast, ...] = ()):
        super().__init__()
        if upstream and len(upstream) != len(config.inputs):
            raise ValueError(f"the Merging network merges {len(config.inputs)} models "
                             f"({', '.join(config.inputs)}); got {len(upstream)}")
        self.config, self.t_out, self.dim = config, t_out, dim
        self.upstream = tuple(upstream)  # plain callables: frozen, not in the state dict
        n = len(config.inputs)
        self.weights = nn.Parameter(torch.full((n,), 1.0 / n))  # (w_s, w_t)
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

    def forward(self, *predictions: torch.Tensor) -> torch.Tensor:
        m = sum(w * p for w, p in zip(self.weights, predictions, strict=True))
        y = self._flatten(m)
        for layer in self.layers:
            y = F.leaky_relu(layer(y), LRELU_SLOPE)
        return m + self._unflatten(y, m.shape[0])

    def predict(self, observed: torch.Tensor, t_out: int) -> torch.Tensor:
        """Observed frames (B, S, D) -> the merged prediction (B, t_out, D)."""
        if not self.upstream:
            raise ValueError("this Merging network has no upstream models to read")
        with torch.no_grad():
            predictions = [f(observed, t_out) for f in self.upstream]
        return self(*predictions)

    def loss(self, window: torch.Tensor, t_out: int,
             generator: torch.Generator | None = None) -> torch.Tensor:
        """MSE of the merged prediction of the window's last ``t_out`` frames (no dropout:
        ``generator`` is unused)."""
        return F.mse_loss(self.predict(window[:, :-t_out], t_out), window[:, -t_out:])

    def configure_optimizer(self) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LRScheduler]:
        c = self.config
        if c.optimizer != "adam":
            raise ValueError(f"unknown optimizer {c.optimizer!r}; the Merging network uses adam")
        opt = torch.optim.Adam(self.parameters(), lr=c.lr, betas=(0.9, 0.999), eps=1e-8)
        return opt, torch.optim.lr_scheduler.StepLR(opt, c.decay_every, c.decay)


def parameter_count(config: MergingConfig, t_out: int, dim: int) -> int:
    sizes = (t_out * dim, *config.widths, t_out * dim)
    return len(config.inputs) + sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))


FAMILY = Family("merging", "Merging network", VARIANTS, official_iterations=ITERATIONS, exports=True,
                build=lambda b: Merging(b.config, b.t_out, dims(b.dataset), b.generator, b.upstream))
