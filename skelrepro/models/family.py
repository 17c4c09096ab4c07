"""The contract a model family keeps with the rest of the harness.

A family is one model file: its configurations (``VARIANTS``, each a :class:`ModelConfig`),
its model class and a :class:`Family` record, listed once in
:mod:`skelrepro.models.registry`, which checks it. Everything else (building a run's
model, training it, reading its budget, loading and scoring a snapshot, counting
parameters for a table) goes through that record, so no other module names a family.

What a model provides (the one loop, :mod:`skelrepro.training.loop`, calls nothing else):

- ``predict(observed, t_out)``: normalized observed frames (B, S, D) -> (B, t_out, D);
- ``configure_optimizer()`` -> ``(optimizer, schedule)``;
- ``train_step(draw, t_out, optimizer, dropout)``: one training iteration; it returns the
  loss it logs (one value per stacked model) and leaves any other logged terms in
  ``terms``. :class:`Forecaster` gives the usual step (the model's ``loss``, backward, the
  global gradient-norm clip ``config.clip``, the optimizer step); a GAN overrides it;
- ``member(i)`` and ``load_member(i, state)``: stacked model ``i`` as a model of its own
  (what a snapshot holds), and back.

A family whose model trains K runs of one shape as one stack (SkelNet) says so
(``Family.stacks``): its ``draw()`` then gives (K, B, L, D) windows and ``dropout`` one
stream per model. That is its speed, not a second contract.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Callable, ClassVar, Mapping

import torch
from torch import nn

from skelrepro.data.specs import get_spec
from skelrepro.eval.protocol import SOURCE_LEN

LRELU_SLOPE = 0.2  # TF's leaky ReLU slope, as every official model uses it


@dataclass(frozen=True)
class ModelConfig:
    """Base of every family's configuration (frozen, so hashable, and part of a run's key)."""

    observed: int = SOURCE_LEN  # frames of a training window before its targets
    # fields a family's config gained after its runs were keyed: they enter a key only when
    # they differ from their default, so every existing run keeps its key
    KEYED_WHEN_SET: ClassVar[tuple[str, ...]] = ()
    # fields a run's key holds under "train" rather than "model", where they were keyed
    # before they moved into the config (training/runs.py: KEYED_TRAIN)
    KEYED_UNDER_TRAIN: ClassVar[tuple[str, ...]] = ()


@dataclass(frozen=True)
class CurveRun:
    """Where a family's learning curve is read: its ``<name>_curve`` job trains one run of
    its first variant, with the first training file of each action held out, and reads its
    training and held-out errors at the profile's snapshots (what its reduced budget is
    checked against)."""

    notebook: str  # the notebook that reads it
    dataset: str
    action: str  # an action, or "all" (one model on every action)
    t_out: int
    stats: str = "per_action"


@dataclass(frozen=True)
class Build:
    """What a family's builder reads: one keyword context for every family."""

    config: Any  # the variant's ModelConfig
    dataset: str
    t_out: int
    generators: tuple[torch.Generator, ...] = ()  # the initial weights' streams, one per model
    upstream: tuple = ()  # the frozen forecasts a merging model reads (empty for the others)

    @property
    def generator(self) -> torch.Generator | None:
        """The one model's stream (a family that does not stack)."""
        return self.generators[0] if self.generators else None


class Forecaster(nn.Module):
    """Base of the models that train one run at a time."""

    config: Any
    terms: dict[str, torch.Tensor]

    def loss(self, window: torch.Tensor, t_out: int,
             generator: torch.Generator | None = None) -> torch.Tensor:
        raise NotImplementedError

    def predict(self, observed: torch.Tensor, t_out: int) -> torch.Tensor:
        raise NotImplementedError

    def configure_optimizer(self) -> tuple[torch.optim.Optimizer, Any]:
        raise NotImplementedError

    def n_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters() if p.requires_grad)

    def member(self, index: int = 0) -> nn.Module:
        return self

    def load_member(self, index: int, state: dict) -> None:
        self.load_state_dict(state)

    def train_step(self, draw, t_out: int, optimizer: torch.optim.Optimizer,
                   generator: torch.Generator | None) -> torch.Tensor:
        """One iteration on one batch (``draw()`` -> (windows, action names))."""
        loss = self.loss(draw()[0], t_out, generator)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.parameters(), self.config.clip)
        optimizer.step()
        return loss


def torch_stream(seed: int, device: str = "cpu") -> torch.Generator:
    return torch.Generator(device=device).manual_seed(seed)


# A run's random streams, by number (training.runs.run_seed): the sampler, dropout, the
# initial weights and the input noise. A family keeps its own mapping, so that no run
# it trained changes.
STREAMS = {"sampler": 0, "dropout": 1, "weights": 2, "noise": 3}


@dataclass(frozen=True)
class Family:
    name: str  # RunConfig.family
    title: str  # how tables name the family
    variants: Mapping[str, Any]  # variant name -> model configuration
    build: Callable[[Build], nn.Module]  # the untrained model
    official_iterations: int  # the budget of the family's official code
    curve: CurveRun | None = None  # its learning-curve job, if it has one
    # what its runs' records keep (experiments/records.py): the plain (first) variant's
    # srnn8 predictions at the budget, for the exports and animations; the body-part errors
    # of these variants' long-term runs (Figure 2); whether it is one of the published
    # baselines, scored on the profile's baseline protocols; and, for a model that always
    # predicts this many frames (CSS: 25), that its shorter rows read its first frames
    exports: bool = False
    part_variants: tuple[str, ...] = ()
    baseline: bool = False
    fixed_horizon: int | None = None
    stacks: bool = False  # its model trains K runs of one shape as one stack
    # the (variant, dataset) its measured speed (speeds.json) is for, when its variants
    # differ enough in size that the others' cost scales with their parameter count
    speed_reference: tuple[str, str] | None = None
    # filled after every other family's runs: a faster trainer for it awaits a decision,
    # and a change of numerics would retrain its runs alone (experiments/fill.py)
    fill_last: bool = False
    streams: Mapping[str, int] = field(default_factory=lambda: dict(STREAMS))
    # dropout's stream from its seed (and the device): get_state() / set_state() as torch's
    dropout_stream: Callable[[int, str], Any] = torch_stream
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

    def model(self, variant: str, dataset: str, t_out: int = 10, seed: int = 0) -> nn.Module:
        """An untrained model of ``variant`` (upstream models, if it reads any, not loaded)."""
        return self.build(Build(self.config(variant), dataset, t_out,
                                (torch.Generator().manual_seed(seed),), ()))

    def parameter_count(self, variant: str, dataset: str, t_out: int = 10) -> int:
        """Trainable parameters of one model of ``variant`` on ``dataset`` (built once)."""
        key = (self.name, variant, dataset, t_out)
        if key not in _COUNTS:
            _COUNTS[key] = self.model(variant, dataset, t_out).n_parameters()
        return _COUNTS[key]

    def check(self) -> None:
        """What the registry holds a family to: a name, variants that are ModelConfigs
        (frozen dataclasses: dataclasses refuses a mutable subclass), a positive budget, a
        stream for each of a run's needs, and a builder that builds a model keeping the
        contract, with parameters."""
        where = f"model family {self.name!r}"
        if not self.name or not self.name.isidentifier():
            raise ValueError(f"{where}: its name must be an identifier")
        if not self.variants:
            raise ValueError(f"{where}: no variants")
        if not isinstance(self.official_iterations, int) or self.official_iterations <= 0:
            raise ValueError(f"{where}: official_iterations must be a positive int, got "
                             f"{self.official_iterations!r}")
        if missing := set(STREAMS) - set(self.streams):
            raise ValueError(f"{where}: no stream for {', '.join(sorted(missing))}")
        for variant, config in self.variants.items():
            if not (is_dataclass(config) and isinstance(config, ModelConfig)):
                raise ValueError(f"{where}: variant {variant!r} is not a ModelConfig dataclass")
            for rule in ("KEYED_WHEN_SET", "KEYED_UNDER_TRAIN"):
                unknown = set(getattr(type(config), rule)) - {f.name for f in fields(config)}
                if unknown:
                    raise ValueError(f"{where}: {rule} names no field: {', '.join(sorted(unknown))}")
        if self.speed_reference and self.speed_reference[0] not in self.variants:
            raise ValueError(f"{where}: its speed_reference names no variant: {self.speed_reference[0]!r}")
        model = self.model(next(iter(self.variants)), "h36m")
        for method in ("predict", "configure_optimizer", "train_step", "member", "load_member"):
            if not callable(getattr(model, method, None)):
                raise ValueError(f"{where}: its model has no {method}()")
        if self.parameter_count(next(iter(self.variants)), "h36m") <= 0:
            raise ValueError(f"{where}: its model has no trainable parameter")


_COUNTS: dict[tuple, int] = {}


def dims(dataset: str) -> int:
    """The normalized pose dims a model of ``dataset`` reads and writes."""
    return len(get_spec(dataset).used_dims)
