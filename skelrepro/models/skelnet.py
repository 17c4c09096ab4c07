"""SkelNet (Guo & Choi 2019), K independent models stacked into one set of tensors.

One step maps the current pose x (normalized used dims) to the next one:

    branch g:  FC -> act -> drop, three times, on the dims of body part g
    shared:    concat(branches [, long prior]) -> FC to the pose -> act -> drop -> + x

K models of one shape (one per action, seed or variant) share one set of stacked tensors,
and the five branches are batched too: layer 1 is one dense matmul whose weight is kept
zero outside the block structure, layers 2-3 are ``bmm`` over (K * branches). Once the
matmuls are compute-bound, stacking more models barely lowers the cost per model
(benchmarks/train_speed.py), but one process then trains many runs with one data pipeline
and one checkpoint. Training uses the hand-written backward of ``skelnet_backprop``; this
module's forward is the autograd reference it is tested against.

The layer-1 block structure is kept by masking w1's gradient (the trainer's backward
masks it; in the autograd path a hook does), so the forward needs no mask multiply.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from skelrepro.data.parts import Partition, get_partition
from skelrepro.models.family import LRELU_SLOPE, Build, Family, ModelConfig
from skelrepro.models.skelnet_backprop import loss_and_grad

ITERATIONS = 30_000  # the official code's budget (per model)
INIT_SCALE = 0.04  # every weight and bias ~ U(-0.04, 0.04), as the official code


@dataclass(frozen=True)
class SkelNetConfig(ModelConfig):
    """One SkelNet variant. Defaults = what the official code ran (docs/protocol.md#skelnet,
    docs/deviations.md), its optimisation included."""

    partition: str = "five"  # a name in parts.py: five / ud / lr / whole (no branches)
    branch_dims: tuple[int, int, int] = (128, 256, 128)  # paper text: (64, 128, 64)
    activation: str = "lrelu"  # lrelu / tanh / identity
    dropout: float = 0.2  # TF keep_prob 0.8
    final_act: bool = True  # activation + dropout after the shared layer, before "+ x"
    residual: bool = True
    long_prior: int = 0  # S > 0 adds the long-prior branch over the last S frames
    prior_dims: tuple[int, int, int] = (1024, 512, 256)
    lr: float = 0.01  # plain SGD, constant
    clip: float = 5.0  # global gradient-norm clip (per model)
    l2: float = 0.001  # explicit 0.001 * sum(0.5 * ||v||^2) over all weights and biases
    KEYED_WHEN_SET = ("observed",)
    KEYED_UNDER_TRAIN = ("lr", "clip", "l2")


# The named configurations of the paper's ablations (Table 3) and of docs/deviations.md.
VARIANTS: dict[str, SkelNetConfig] = {
    "skelnet": SkelNetConfig(),
    "paper_widths": SkelNetConfig(branch_dims=(64, 128, 64)),
    "no_final_act": SkelNetConfig(final_act=False),
    "tanh": SkelNetConfig(activation="tanh"),
    "no_residual": SkelNetConfig(residual=False),
    "no_branches": SkelNetConfig(partition="whole"),
    "no_branches_no_lrelu": SkelNetConfig(partition="whole", activation="identity"),
    "no_branches_no_lrelu_no_dropout": SkelNetConfig(
        partition="whole", activation="identity", dropout=0.0
    ),
    "no_dropout": SkelNetConfig(dropout=0.0),
    "ud": SkelNetConfig(partition="ud"),
    "lr": SkelNetConfig(partition="lr"),
    "long_prior": SkelNetConfig(long_prior=10),
}


def _activation(name: str):
    if name == "lrelu":
        return lambda z: F.leaky_relu(z, LRELU_SLOPE)
    if name == "tanh":
        return torch.tanh
    if name == "identity":
        return lambda z: z
    raise ValueError(f"unknown activation {name!r}; use lrelu, tanh or identity")


class StackedSkelNet(nn.Module):
    """K SkelNets of one configuration; inputs and outputs carry a leading K axis."""

    def __init__(self, config: SkelNetConfig, dataset: str, k: int,
                 generators: list[torch.Generator]):
        """``generators``: one per model; model i's initial weights and dropout masks come
        from generator i only, so a run does not depend on which others it is stacked with."""
        super().__init__()
        if len(generators) != k:
            raise ValueError(f"need one generator per model ({k}), got {len(generators)}")
        self.generators = generators
        self.dropout_rngs = [MaskStream(gen.initial_seed()) for gen in generators]
        self.terms: dict[str, torch.Tensor] = {}
        self.config = config
        self.dataset = dataset
        self.k = k
        part: Partition = get_partition(dataset, config.partition)
        self.dim = part.dim
        self.groups = len(part.groups)
        h1, h2, h3 = config.branch_dims
        mask = torch.zeros(self.dim, self.groups * h1)
        for g, idx in enumerate(part.groups):
            mask[list(idx), g * h1 : (g + 1) * h1] = 1.0
        self.register_buffer("mask1", mask)
        g = self.groups

        def uniform(k_rows: int, *shape: int) -> nn.Parameter:
            per_model = k_rows // k  # 1, or the number of branches for branch-stacked weights
            rows = [torch.rand(per_model, *shape, generator=gen, device=gen.device)
                    for gen in generators]
            return nn.Parameter((torch.cat(rows) * 2 - 1) * INIT_SCALE)

        self.w1, self.b1 = uniform(k, self.dim, g * h1), uniform(k, 1, g * h1)
        self.w2, self.b2 = uniform(k * g, h1, h2), uniform(k * g, 1, h2)
        self.w3, self.b3 = uniform(k * g, h2, h3), uniform(k * g, 1, h3)
        features = g * h3
        if config.long_prior:
            p1, p2, p3 = config.prior_dims
            self.wp1, self.bp1 = uniform(k, config.long_prior * self.dim, p1), uniform(k, 1, p1)
            self.wp2, self.bp2 = uniform(k, p1, p2), uniform(k, 1, p2)
            self.wp3, self.bp3 = uniform(k, p2, p3), uniform(k, 1, p3)
            features += p3
        self.ws, self.bs = uniform(k, features, self.dim), uniform(k, 1, self.dim)
        with torch.no_grad():
            self.w1.mul_(self.mask1)
        self.act = _activation(config.activation)
        self.w1.register_hook(lambda grad: grad * self.mask1)

    def draw_dropout(self, t_out: int, batch: int,
                     streams: list["MaskStream"] | None = None) -> dict[str, torch.Tensor] | None:
        """Inverted-dropout keep masks (0 or 1/(1-p)) for a whole training rollout.

        One bulk draw per model from its own PCG64 stream (``streams``, by default the
        model's own: so a run's masks do not depend on
        its companions): 16 random bits per unit, kept when they are >= round(p * 2^16)
        (p = 0.2 -> 13107 / 65536 = 0.199997), computed with float arithmetic because
        boolean tensors and torch's Mersenne Twister are slow on this CPU. Indexed by step:
        branch layers "1".."3" give (K, G, B, h), "p1".."p3" (K, B, p), "s" (K, B, dim).
        """
        p = self.config.dropout
        if not p:
            return None
        g, (h1, h2, h3) = self.groups, self.config.branch_dims
        widths = {"1": g * h1, "2": g * h2, "3": g * h3}
        if self.config.long_prior:
            widths.update(zip(("p1", "p2", "p3"), self.config.prior_dims))
        if self.config.final_act:
            widths["s"] = self.dim
        n = t_out * batch * sum(widths.values())
        bulk = torch.empty(self.k, n + (-n) % 4)
        for row, rng in zip(bulk, streams or self.dropout_rngs):
            row.copy_(torch.from_numpy(rng.random_raw(len(row) // 4).view(np.uint16)))
        cut = round(p * 65536)
        bulk.add_(65536 - cut).mul_(1.0 / 65536).floor_().mul_(1.0 / (1.0 - cut / 65536))
        bulk = bulk.to(self.w1.device, self.w1.dtype)
        out, start = {}, 0
        for name, width in widths.items():
            chunk = bulk[:, start:start + t_out * batch * width]
            start += t_out * batch * width
            shape = (g, batch, width // g) if name in ("1", "2", "3") else (batch, width)
            out[name] = chunk.view(self.k, t_out, *shape).transpose(0, 1)
        return out

    def _fc(self, x: torch.Tensor, name: str) -> torch.Tensor:
        return torch.baddbmm(getattr(self, "b" + name), x, getattr(self, "w" + name))

    def step(self, x: torch.Tensor, history: torch.Tensor | None = None,
             keep: dict[str, torch.Tensor] | None = None) -> torch.Tensor:
        """One pose step. x: (K, B, dim); history: (K, B, S * dim) for the long prior;
        keep: this step's dropout masks (None: no dropout, as in evaluation)."""
        k, b, _ = x.shape
        h1, h2, h3 = self.config.branch_dims
        g = self.groups

        def layer(z, name):
            z = self.act(self._fc(z, name))
            return z * keep[name] if keep else z

        def branch_layer(z, name):  # z: (K*G, B, h) -> masks of shape (K, G, B, h)
            z = self.act(z)
            return (z.view(k, g, b, -1) * keep[name]).view(k * g, b, -1) if keep else z

        h = self._fc(x, "1").view(k, b, g, h1).transpose(1, 2).reshape(k * g, b, h1)
        h = branch_layer(h, "1")
        h = branch_layer(self._fc(branch_layer(self._fc(h, "2"), "2"), "3"), "3")
        h = h.view(k, g, b, h3).transpose(1, 2).reshape(k, b, g * h3)
        if self.config.long_prior:
            p = layer(layer(layer(history, "p1"), "p2"), "p3")
            h = torch.cat([h, p], dim=-1)
        y = self._fc(h, "s")
        if self.config.final_act:
            y = self.act(y)
            y = y * keep["s"] if keep else y
        return x + y if self.config.residual else y

    def rollout(self, observed: torch.Tensor, t_out: int,
                dropout: dict[str, torch.Tensor] | None = None) -> torch.Tensor:
        """Autoregressive prediction from the observed frames (K, B, S, dim) -> (K, B, T, dim).

        Only the last observed frame seeds plain SkelNet; the long prior also reads the
        last S frames and slides that window over its own outputs. In training mode the
        dropout masks are ``dropout`` (from :meth:`draw_dropout`), drawn here if not given.
        """
        if self.training and dropout is None:
            dropout = self.draw_dropout(t_out, observed.shape[1])
        if not self.training:
            dropout = None
        x = observed[:, :, -1]
        s = self.config.long_prior
        window = observed[:, :, -s:] if s else None
        outputs = []
        for t in range(t_out):
            history = window.flatten(2) if s else None
            keep = {name: m[t] for name, m in dropout.items()} if dropout else None
            x = self.step(x, history, keep)
            outputs.append(x)
            if s:
                window = torch.cat([window[:, :, 1:], x[:, :, None]], dim=2)
        return torch.stack(outputs, dim=2)

    def per_model_sq_norm(self) -> torch.Tensor:
        """(K,) sum of squares of every real weight and bias of each model (for the L2 term)."""
        total = torch.zeros(self.k, device=self.w1.device)
        for name, p in self.named_parameters():
            total = total + _per_model(p, self.k).pow(2).sum(dim=1)
        return total

    def n_parameters(self) -> int:
        """Trainable parameters of one model (masked-out layer-1 entries excluded)."""
        total = 0
        for name, p in self.named_parameters():
            total += int(self.mask1.sum()) if name == "w1" else p.numel() // self.k
        return total

    def member_state(self, index: int) -> dict[str, torch.Tensor]:
        """Model ``index``'s parameters, shaped as in a K = 1 model (a snapshot's ``state``)."""
        state = {name: _per_model(p, self.k)[index].reshape((-1,) + p.shape[1:]).clone()
                 for name, p in self.named_parameters()}
        state["mask1"] = self.mask1.clone()
        return state

    def load_member(self, index: int, state: dict[str, torch.Tensor]) -> None:
        """Put a K = 1 state (from :meth:`member_state`) into slot ``index``."""
        with torch.no_grad():
            for name, p in self.named_parameters():
                _per_model(p, self.k)[index] = state[name].reshape(-1).to(p.device, p.dtype)

    def predict(self, observed: torch.Tensor, t_out: int) -> torch.Tensor:
        """A stack of one as a forecaster: (B, S, D) -> (B, t_out, D)."""
        if self.k != 1:
            raise ValueError(f"predict reads one model; this stack holds {self.k}")
        return self.rollout(observed[None], t_out)[0]

    def configure_optimizer(self) -> tuple["ClippedSGD", "ConstantRate"]:
        """Plain SGD with a per-model clip and an explicit L2 term, at a constant rate (its
        config's lr, clip and l2)."""
        c = self.config
        return ClippedSGD(c.lr, c.clip, c.l2), ConstantRate()

    def train_step(self, draw, t_out: int, optimizer: "ClippedSGD",
                   dropout: list["MaskStream"] | None = None) -> torch.Tensor:
        """One iteration of every stacked model on its own batch (``draw()`` -> ((K, B, S +
        t_out, D) windows, actions)); returns the per-model loss, the MSE in ``terms``.
        ``dropout``: each model's mask stream (default: the model's own)."""
        windows = draw()[0]
        observed, target = windows[:, :, :-t_out].contiguous(), windows[:, :, -t_out:].contiguous()
        loss, self.terms["mse"] = self.sgd_step(observed, target, optimizer, dropout)
        return loss

    def sgd_step(self, observed: torch.Tensor, target: torch.Tensor, optimizer: "ClippedSGD",
                 streams: list["MaskStream"] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """The step on given batches, with the hand-written gradients (skelnet_backprop):
        per-model (loss, mse)."""
        dropout = self.draw_dropout(target.shape[2], target.shape[1], streams)
        loss, mse = loss_and_grad(self, observed, target, optimizer.l2, dropout)
        optimizer.step(self)
        return loss, mse

    def autograd_step(self, observed: torch.Tensor, target: torch.Tensor, optimizer: "ClippedSGD",
                      dropout: dict[str, torch.Tensor] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """The same step through autograd: the reference the hand-written one is tested against."""
        self.zero_grad(set_to_none=True)
        pred = self.rollout(observed, target.shape[2], dropout)
        mse = (pred - target).pow(2).mean(dim=(1, 2, 3))
        loss = mse + optimizer.l2 * 0.5 * self.per_model_sq_norm()
        loss.sum().backward()
        optimizer.step(self)
        return loss.detach(), mse.detach()

    def member(self, index: int = 0) -> "StackedSkelNet":
        """A K = 1 copy holding model ``index`` (what its snapshot holds)."""
        one = StackedSkelNet(self.config, self.dataset, 1, [torch.Generator().manual_seed(0)])
        one.generators, one.dropout_rngs = [self.generators[index]], [self.dropout_rngs[index]]
        one.load_state_dict(self.member_state(index))
        return one.to(self.w1.device)


class MaskStream:
    """One stacked model's dropout stream: numpy's PCG64 (its bulk draws are fast here),
    with torch.Generator's ``get_state`` / ``set_state``, so the loop keeps it as any other."""

    def __init__(self, seed: int, device: str = "cpu"):
        self.bits = np.random.PCG64(seed)

    def random_raw(self, n: int) -> np.ndarray:
        return self.bits.random_raw(n)

    def get_state(self) -> dict:
        return self.bits.state

    def set_state(self, state: dict) -> None:
        self.bits.state = state


class ConstantRate:
    """SkelNet's schedule: the rate stays as configured (the loop steps a schedule for
    every family). Like ClippedSGD it keeps no state, so a stack's checkpoints hold none."""

    def step(self) -> None:
        pass


@dataclass(frozen=True)
class ClippedSGD:
    """SkelNet's optimizer as the official code runs it: plain SGD at a constant rate, each
    stacked model's gradient clipped to global norm ``clip`` on its own; ``l2`` weighs the
    explicit ``0.5 * ||v||^2`` term of the loss."""

    lr: float
    clip: float
    l2: float

    def step(self, model: StackedSkelNet) -> None:
        with torch.no_grad():
            params = list(model.parameters())
            sq = sum(p.grad.reshape(model.k, -1).pow(2).sum(dim=1) for p in params)
            scale = self.clip / torch.clamp(sq.sqrt(), min=self.clip)
            for p in params:
                g = p.grad.reshape(model.k, -1) * scale[:, None]
                p.sub_(self.lr * g.reshape(p.shape))


def _per_model(p: torch.Tensor, k: int) -> torch.Tensor:
    """View a stacked parameter as (K, -1) (branch-stacked tensors are K-major)."""
    return p.reshape(k, -1)


def _build(b: Build) -> StackedSkelNet:
    generators = list(b.generators) or [torch.Generator().manual_seed(0)]
    return StackedSkelNet(b.config, b.dataset, len(generators), generators)


# Its dropout masks come from the initial weights' stream (2), its input noise from stream 1
FAMILY = Family("skelnet", "SkelNet", VARIANTS, build=_build, official_iterations=ITERATIONS,
                exports=True, part_variants=("skelnet", "no_branches"), stacks=True,
                speed_reference=("skelnet", "h36m"),
                streams={"sampler": 0, "noise": 1, "weights": 2, "dropout": 2}, dropout_stream=MaskStream)
