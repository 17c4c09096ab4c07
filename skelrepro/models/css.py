"""CSS, the convolutional sequence-to-sequence GAN of Li et al. (CVPR 2018), as its official
TensorFlow code builds and trains it (github.com/chaneyddtt/Convolutional-Sequence-to-
Sequence-Model-for-Human-Dynamics; every fact below was read from that code).

One model for every action predicts 25 frames; short-term errors are its first 10. Two
convolutional encoders read the observed poses as a (time x pose-dim) image: the long-term
encoder (LTE) the first 49 observed frames once, the short-term encoder (STE) a sliding
20-frame window at every step. A fully connected decoder turns both codes into the next
pose, added to the window's last frame (a residual):

    h_L = LTE(x_{0:49}),   y_t = Dec([h_L, STE(w_t)]) + w_t[-1],
    w_{t+1} = [w_t[1:], 0.95 y_t + 0.05 x_{51+t}]      (scheduled sampling, training only)

A discriminator on the whole 75-frame sequence, conditioned on the action's one-hot code,
adds a non-saturating GAN term to the reconstruction MSE (weight 0.01). Each iteration is one
discriminator step on one batch, then one generator step on a fresh batch; two Adams at 5e-5
with coupled L2 0.001 on the weights; no gradient clipping (the model owns its step:
``train_step``); 20,000 iterations.

The official code's two slips are reproduced by default (variant ``css``) and fixed in
``css_fixed``: scheduled sampling mixes the prediction of frame 50+t with the true frame
51+t, and the discriminator's fake sequence skips frame 49 and repeats frame 50.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from skelrepro.data.specs import get_spec
from skelrepro.models.family import CurveRun, Family, Forecaster, ModelConfig, dims

ITERATIONS = 20_000  # the official default (its released checkpoint is 24,000, chosen on the test set)
PADDING = {"h36m": "same", "cmu": "valid"}  # the official H3.6M and CMU encoders differ only so
KERNEL, STRIDE = (2, 7), 2  # (time, pose dim)
DROPOUT = (0.2, 0.2, 0.5)  # after each of an encoder's three convolutions


@dataclass(frozen=True)
class CSSConfig(ModelConfig):
    observed: int = 50  # frames of a training window before the 25 targets
    long_frames: int = 49  # the LTE's input: observed frames 0..48 (frame 49 is never in it)
    short_frames: int = 20  # the STE's sliding window
    filters: int = 16  # nf of the generator's encoders (channels 4nf, 8nf, 8nf)
    d_filters: int = 32  # nf of the discriminator's
    code: int = 512
    sampling: float = 0.95  # weight of the prediction in the next window frame (training)
    gan: float = 0.01  # weight of the adversarial term in the generator's loss
    l2: float = 0.001  # coupled L2, 0.001 * |W|^2 / 2 on every weight (no bias)
    lr: float = 5e-5
    decay: float = 0.99
    decay_every: int = 10_000
    faithful: bool = True  # the official slips (mixing with frame 51+t; fake skips frame 49)


VARIANTS: dict[str, CSSConfig] = {
    "css": CSSConfig(),
    "css_fixed": CSSConfig(faithful=False),
    "css_no_gan": CSSConfig(gan=0.0),  # reconstruction only (ours): ~2.5x cheaper on CPU
}


@contextmanager
def denormals_flushed():
    """Denormal floats read as zero while it runs (torch's process-wide flag, set back after):
    CSS's updates meet many of them, and ran 3-4x slower on CPU without it."""
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


@contextmanager
def frozen(params: list[nn.Parameter]):
    """The graph built while it runs asks no gradient of ``params``."""
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


def _tf_padding(size: int, kernel: int, padding: str) -> tuple[int, int]:
    """TF's padding along one axis at stride 2: SAME pads to ceil(size / 2) outputs, the
    odd pixel at the end; VALID pads nothing."""
    if padding == "valid":
        return 0, 0
    total = max((-(-size // STRIDE) - 1) * STRIDE + kernel - size, 0)
    return total // 2, total - total // 2


def _mask(shape: tuple[int, ...], p: float, generator: torch.Generator | None, like: torch.Tensor) -> torch.Tensor:
    """Dropout's scaled keep-mask, of ``like``'s dtype and device."""
    keep = 1.0 - p
    return (torch.rand(shape, generator=generator, device=like.device) < keep).to(like.dtype) / keep


class Encoder(nn.Module):
    """Three strided (2 x 7) convolutions without bias, each LReLU(0.2) and dropout, then a
    linear layer on the flattened (time, dim, channel) features (TF's NHWC order)."""

    def __init__(self, frames: int, dim: int, filters: int, out: int, padding: str):
        super().__init__()
        channels = (1, 4 * filters, 8 * filters, 8 * filters)
        self.convs = nn.ModuleList(nn.Conv2d(a, b, KERNEL, STRIDE, bias=False)
                                   for a, b in zip(channels, channels[1:]))
        self.pads, self.shapes, (t, d) = [], [], (frames, dim)
        for conv in self.convs:
            pt, pd = _tf_padding(t, KERNEL[0], padding), _tf_padding(d, KERNEL[1], padding)
            self.pads.append((*pd, *pt))  # F.pad order: last axis (dim) first
            t = (t + sum(pt) - KERNEL[0]) // STRIDE + 1
            d = (d + sum(pd) - KERNEL[1]) // STRIDE + 1
            self.shapes.append((t, d, conv.out_channels))  # each convolution's output (NHWC)
        self.out_shape = self.shapes[-1]
        self.fc = nn.Linear(t * d * channels[-1], out)

    def masks(self, batch: int, generator: torch.Generator | None) -> list[torch.Tensor]:
        """The dropout masks of one training pass over ``batch`` windows (NHWC), drawn in the
        order the pass itself draws them."""
        return [_mask((batch, *shape), p, generator, self.fc.weight) for shape, p in zip(self.shapes, DROPOUT)]

    def forward(self, x: torch.Tensor, generator: torch.Generator | None,
                masks: list[torch.Tensor] | None = None) -> torch.Tensor:
        """``masks``: drawn beforehand by ``masks()`` where one pass stands for several
        (else each layer draws its own)."""
        # channels last (TF's NHWC): ~1.6x faster convolutions on CPU, and a free flatten
        h = x[:, None].contiguous(memory_format=torch.channels_last)  # (B, 1, T, D)
        for i, (conv, pad, p) in enumerate(zip(self.convs, self.pads, DROPOUT)):
            h = F.leaky_relu(conv(F.pad(h, pad)), 0.2)
            if self.training:
                mask = masks[i] if masks is not None else _mask(h.permute(0, 2, 3, 1).shape, p, generator, h)
                h = h * mask.permute(0, 3, 1, 2)
        return self.fc(h.permute(0, 2, 3, 1).flatten(1))


class CSS(Forecaster):
    """CSS on ``dim`` normalized pose dims; ``actions`` are the dataset's (the discriminator's
    one-hot code, alphabetical as the official LabelEncoder; the LTE's unused class logits)."""

    def __init__(self, config: CSSConfig, dim: int, actions: tuple[str, ...], padding: str,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.config, self.dim = config, dim
        self.actions = tuple(sorted(actions))
        c, n = config, len(actions)
        window = c.observed + 25
        self.lte = Encoder(c.long_frames, dim, c.filters, c.code + n, padding)
        self.ste = Encoder(c.short_frames, dim, c.filters, c.code, padding)
        self.dec_1, self.dec_2 = nn.Linear(2 * c.code, c.code), nn.Linear(c.code, dim)
        self.disc = Encoder(window, dim, c.d_filters, c.code, padding)
        self.d_1, self.d_2 = nn.Linear(c.code + n, 256), nn.Linear(256, 1)
        for name, p in self.named_parameters():  # TF's defaults: Glorot weights, zero biases
            if name.endswith("bias"):
                nn.init.zeros_(p)
            else:
                nn.init.xavier_uniform_(p, generator=generator)
        self.to(memory_format=torch.channels_last)  # the conv kernels (after drawing them)
        self.terms: dict[str, torch.Tensor] = {}

    def generator_parameters(self) -> list[nn.Parameter]:
        return [p for n, p in self.named_parameters() if not n.startswith(("disc.", "d_"))]

    def discriminator_parameters(self) -> list[nn.Parameter]:
        return [p for n, p in self.named_parameters() if n.startswith(("disc.", "d_"))]

    def rollout(self, observed: torch.Tensor, t_out: int, truth: torch.Tensor | None = None,
                generator: torch.Generator | None = None) -> torch.Tensor:
        """(B, 50, dim) observed -> (B, t_out, dim). In training, ``truth`` (the targets)
        enters each next window frame with weight 1 - sampling (scheduled sampling)."""
        c = self.config
        h_long = self.lte(observed[:, : c.long_frames], generator)[:, : c.code]
        win, outs = observed[:, -c.short_frames:], []
        shift = 1 if c.faithful else 0  # the official mixes y_t with frame 51+t
        for t in range(t_out):
            h = F.leaky_relu(self.dec_1(torch.cat([h_long, self.ste(win, generator)], 1)), 0.2)
            if self.training:
                h = h * _mask(h.shape, 0.5, generator, h)
            y = self.dec_2(h) + win[:, -1]
            outs.append(y)
            nxt = y
            if truth is not None and t + shift < truth.shape[1]:
                nxt = c.sampling * y + (1.0 - c.sampling) * truth[:, t + shift]
            win = torch.cat([win[:, 1:], nxt[:, None]], 1)
        return torch.stack(outs, 1)

    def predict(self, observed: torch.Tensor, t_out: int) -> torch.Tensor:
        return self.rollout(observed, t_out)

    def fake(self, window: torch.Tensor, predicted: torch.Tensor) -> torch.Tensor:
        """The discriminator's generated sequence: the observed frames, then the prediction
        (official: frames 0..48, the true frame 50, the prediction, 75 frames in all)."""
        s = self.config.observed
        head = torch.cat([window[:, : s - 1], window[:, s : s + 1]], 1) if self.config.faithful else window[:, :s]
        return torch.cat([head, predicted], 1)

    def discriminate(self, seq: torch.Tensor, labels: torch.Tensor, generator: torch.Generator | None,
                     masks: list[torch.Tensor] | None = None) -> torch.Tensor:
        h = F.relu(self.disc(seq, generator, masks))
        one_hot = F.one_hot(labels, len(self.actions)).to(seq.dtype)
        return self.d_2(F.relu(self.d_1(torch.cat([h, one_hot], 1))))[:, 0]

    def labels(self, actions: list[str]) -> torch.Tensor:
        return torch.tensor([self.actions.index(a) for a in actions], device=self.dec_2.weight.device)

    def d_step(self, window: torch.Tensor, labels: torch.Tensor, optimizer: torch.optim.Optimizer,
               generator: torch.Generator | None) -> torch.Tensor:
        """One discriminator update: real windows against the generator's (dropout on, no
        gradient to it). Both go through the discriminator as one batch, with the masks the
        two passes would draw (the real's, then the fake's)."""
        s = self.config.observed
        with torch.no_grad():
            predicted = self.rollout(window[:, :s], window.shape[1] - s, window[:, s:], generator)
        real_masks = self.disc.masks(len(window), generator)
        fake_masks = self.disc.masks(len(window), generator)
        both = torch.cat([window, self.fake(window, predicted)])
        real, fake = self.discriminate(both, torch.cat([labels, labels]), generator,
                                       [torch.cat(m) for m in zip(real_masks, fake_masks)]).split(len(window))
        loss = (F.binary_cross_entropy_with_logits(real, torch.ones_like(real))
                + F.binary_cross_entropy_with_logits(fake, torch.zeros_like(fake)))
        self._update(loss, optimizer, self.discriminator_parameters())
        return loss.detach()

    def g_step(self, window: torch.Tensor, labels: torch.Tensor, optimizer: torch.optim.Optimizer,
               generator: torch.Generator | None) -> tuple[torch.Tensor, torch.Tensor]:
        """One generator update: reconstruction MSE plus the non-saturating GAN term. The
        discriminator's weights take no gradient from it (its optimizer does not step here),
        so its backward computes only what reaches the prediction: the same gradients, about
        6% fewer operations an iteration."""
        s = self.config.observed
        predicted = self.rollout(window[:, :s], window.shape[1] - s, window[:, s:], generator)
        rec = F.mse_loss(predicted, window[:, s:])
        adv = rec.new_zeros(())
        if self.config.gan:
            with frozen(self.discriminator_parameters()):
                score = self.discriminate(self.fake(window, predicted), labels, generator)
            adv = F.binary_cross_entropy_with_logits(score, torch.ones_like(score))
        self._update(rec + self.config.gan * adv, optimizer, self.generator_parameters())
        return rec.detach(), adv.detach()

    def _update(self, loss: torch.Tensor, optimizer: torch.optim.Optimizer,
                own: list[nn.Parameter]) -> None:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        mine = {id(p) for p in own}
        for p in self.parameters():  # Adam steps only parameters that have a gradient
            if id(p) not in mine:
                p.grad = None
        optimizer.step()

    def train_step(self, draw, t_out: int, optimizer: torch.optim.Optimizer,
                   generator: torch.Generator | None) -> torch.Tensor:
        """One official iteration: a discriminator step on one batch, then a generator step
        on a fresh one (``draw()`` -> (windows, action names)), denormals flushed. Returns
        the generator's loss."""
        with denormals_flushed():
            d_loss = self.d_step(*self._batch(draw), optimizer, generator) if self.config.gan else None
            rec, adv = self.g_step(*self._batch(draw), optimizer, generator)
        self.terms = {"mse": rec, "adversarial": adv, **({"discriminator": d_loss} if d_loss is not None else {})}
        return rec + self.config.gan * adv

    def _batch(self, draw) -> tuple[torch.Tensor, torch.Tensor]:
        window, actions = draw()
        return window, self.labels(actions)

    def configure_optimizer(self) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LRScheduler]:
        """One Adam over both networks (TF defaults), coupled L2 on the weights only. The
        official code's two Adams are this one: each update leaves the other network's
        parameters without a gradient, and Adam steps only the parameters that have one."""
        c = self.config
        weights = [p for n, p in self.named_parameters() if not n.endswith("bias")]
        biases = [p for n, p in self.named_parameters() if n.endswith("bias")]
        opt = torch.optim.Adam([{"params": weights, "weight_decay": c.l2},
                                {"params": biases, "weight_decay": 0.0}],
                               lr=c.lr, betas=(0.9, 0.999), eps=1e-8, fused=True)
        return opt, torch.optim.lr_scheduler.StepLR(opt, c.decay_every, c.decay)


def part_counts(model: CSS) -> dict[str, int]:
    """Parameters per part (the tests hold them to the counts of the official graph)."""
    def count(ps):
        return sum(p.numel() for p in ps)
    gen = count(model.generator_parameters())
    return {"generator": gen, "discriminator": count(model.discriminator_parameters()),
            "lte": count(model.lte.parameters()), "ste": count(model.ste.parameters()),
            "decoder": count([*model.dec_1.parameters(), *model.dec_2.parameters()]),
            "dead_logits": (len(model.actions)) * (model.lte.fc.in_features + 1)}


FAMILY = Family("css", "CSS", VARIANTS,
                build=lambda b: CSS(b.config, dims(b.dataset), get_spec(b.dataset).actions,
                                    PADDING[b.dataset], b.generator),
                official_iterations=ITERATIONS, code_version=3, exports=True, baseline=True,
                fixed_horizon=25, fill_last=True,
                curve=CurveRun("08", "h36m", "all", 25, stats="pooled"))  # as it is reported
