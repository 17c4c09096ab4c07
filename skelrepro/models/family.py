"""The contract a model family keeps with the rest of the harness.

A family is one model file: its configurations (``VARIANTS``), its model class and a
:class:`Family` record, listed once in :mod:`skelrepro.models.registry`. Everything else
(building a run's model, training it, reading its budget, loading and scoring a
snapshot, counting parameters for a table) goes through that record, so no other module
names a family.

What a model provides:

- ``predict(observed, t_out)``: normalized observed frames (B, S, D) -> (B, t_out, D);
- ``configure_optimizer()``: its optimizer and learning-rate schedule;
- ``train_step(draw, t_out, optimizer, generator)``: one training iteration, returning the
  loss it logs. :class:`Forecaster` gives the usual one (the model's ``loss``, backward,
  the global gradient-norm clip ``config.clip``, the optimizer step); a GAN overrides it
  with its two updates;
- its config's ``observed``: the observed frames of a training window.

SkelNet keeps the same methods on a stack of K models (:class:`StackedSkelNet`), trained
together by the stacked loop: that is its speed, not a second contract.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import torch
from torch import nn

from skelrepro.data.specs import get_spec

LRELU_SLOPE = 0.2  # TF's leaky ReLU slope, as every official model uses it


class Forecaster(nn.Module):
    """Base of the generically trained models: the loop calls ``train_step``."""

    config: Any

    def loss(self, window: torch.Tensor, t_out: int,
             generator: torch.Generator | None = None) -> torch.Tensor:
        raise NotImplementedError

    def predict(self, observed: torch.Tensor, t_out: int) -> torch.Tensor:
        raise NotImplementedError

    def n_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters() if p.requires_grad)

    def train_step(self, draw, t_out: int, optimizer: torch.optim.Optimizer,
                   generator: torch.Generator | None) -> torch.Tensor:
        """One iteration on one batch (``draw()`` -> (windows, action names))."""
        loss = self.loss(draw()[0], t_out, generator)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.parameters(), self.config.clip)
        optimizer.step()
        return loss


# build(config, dataset, t_out, generator, upstream) -> the untrained model; ``upstream``:
# the frozen forecasts a merging model reads (empty for the others)
Builder = Callable[[Any, str, int, "torch.Generator | None", tuple], nn.Module]


@dataclass(frozen=True)
class Family:
    name: str  # RunConfig.family
    title: str  # how tables name the family
    variants: Mapping[str, Any]  # variant name -> model configuration
    build: Builder
    official_iterations: int  # the budget of the family's official code
    stacked: bool = False  # trained by the stacked SkelNet loop instead of the generic one
    # this family's training code version: it enters the keys of the family's runs (and of
    # runs that read them), so bumping it when a change alters trained weights retrains
    # this family alone. Every family starts at 2, the harness-wide version it replaced.
    code_version: int = 2

    def config(self, variant: str):
        try:
            return self.variants[variant]
        except KeyError:
            raise ValueError(f"unknown {self.name} variant {variant!r}; known: "
                             f"{', '.join(self.variants)}") from None

    def parameter_count(self, variant: str, dataset: str, t_out: int = 10) -> int:
        """Trainable parameters of one model of ``variant`` on ``dataset`` (built once)."""
        key = (self.name, variant, dataset, t_out)
        if key not in _COUNTS:
            model = self.build(self.config(variant), dataset, t_out, torch.Generator().manual_seed(0), ())
            _COUNTS[key] = model.n_parameters()
        return _COUNTS[key]


_COUNTS: dict[tuple, int] = {}


def dims(dataset: str) -> int:
    """The normalized pose dims a model of ``dataset`` reads and writes."""
    return len(get_spec(dataset).used_dims)
