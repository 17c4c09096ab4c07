"""A model family is one model file plus a registry entry: this file adds one (a one-layer
linear forecaster) without touching any module of the package, and takes it through the
harness's own path: plan, train, resume, evaluate, table."""
from __future__ import annotations

import dataclasses
import io
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from skelrepro.__main__ import main
from skelrepro.data.manifest import data_id
from skelrepro.experiments.evaldata import available, evaluate_runs
from skelrepro.experiments.plan import Job
from skelrepro.experiments.profiles import get_profile
from skelrepro.models import registry
from skelrepro.models.family import CurveRun, Family, Forecaster, ModelConfig, dims
from skelrepro.reporting.tables import summary_rows, with_aggregates
from skelrepro.training.checkpoints import resume_iteration
from skelrepro.training.runs import RunConfig, snapshot_path
from skelrepro.training.loop import TrainRequest
from skelrepro.training.scheduler import train_runs


@dataclass(frozen=True)
class LinearConfig(ModelConfig):
    observed: int = 10
    lr: float = 0.05
    clip: float = 5.0


class LinearForecaster(Forecaster):
    """x_{t+1} = x_t + x_t W + b, rolled out from the last observed frame."""

    def __init__(self, config: LinearConfig, dim: int, generator: torch.Generator | None):
        super().__init__()
        self.config = config
        self.w = nn.Parameter(torch.randn(dim, dim, generator=generator) * 1e-3)
        self.b = nn.Parameter(torch.zeros(dim))

    def predict(self, observed: torch.Tensor, t_out: int) -> torch.Tensor:
        x, out = observed[:, -1], []
        for _ in range(t_out):
            x = x + x @ self.w + self.b
            out.append(x)
        return torch.stack(out, dim=1)

    def loss(self, window, t_out, generator=None):
        return F.mse_loss(self.predict(window[:, :-t_out], t_out), window[:, -t_out:])

    def configure_optimizer(self):
        opt = torch.optim.SGD(self.parameters(), lr=self.config.lr)
        return opt, torch.optim.lr_scheduler.StepLR(opt, 1, 1.0)


LINEAR = Family("linear", "linear forecaster", {"linear": LinearConfig()}, official_iterations=8,
                build=lambda b: LinearForecaster(b.config, dims(b.dataset), b.generator))


@pytest.fixture
def linear_family(monkeypatch, tmp_path):
    monkeypatch.setitem(registry.FAMILIES, LINEAR.name, LINEAR)
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache"))
    return LINEAR


def test_a_new_family_trains_resumes_evaluates_and_tables_through_the_harness(linear_family, synthetic_root, tmp_path):
    avail, did = available(synthetic_root), data_id(synthetic_root)
    action = avail["h36m"][0]
    run = RunConfig("h36m", action, 10, family="linear", variant="linear")
    budget = get_profile("smoke").budget("linear")  # no profile lists it: the official budget
    assert budget == 8
    job = Job("linear", (run,), budget, snapshots=(4,))

    train_runs(list(job.runs), TrainRequest(synthetic_root, did, 4, job.snapshots))  # killed at 4, resumed
    assert resume_iteration(run, did) == 4
    train_runs(list(job.runs), TrainRequest(synthetic_root, did, job.iterations, job.snapshots))
    assert resume_iteration(run, did) == 8
    assert snapshot_path(run, did, 4).is_file() and snapshot_path(run, did, 8).is_file()

    evals = evaluate_runs([run], synthetic_root, avail, job.iterations, "srnn8")
    ev = evals[(run, action)]
    assert ev.pred.shape == ev.target.shape and np.isfinite(ev.errors).all()
    learned = torch.load(snapshot_path(run, did, 8))["state"]["w"]
    assert learned.abs().max() > 1e-2  # it trained (the initial weights are ~1e-3)

    rows = summary_rows("h36m", "srnn8", linear_family.title, action, ev.summary(), 10,
                        len(ev.windows), ("MoF10",))
    table = with_aggregates(rows)
    assert set(table["method"]) == {"linear forecaster"}
    row = table[(table["action"] == action) & (table["metric"] == "MoF10")]
    assert row["value"].item() == pytest.approx(ev.summary()["MoF10"])
    assert linear_family.parameter_count("linear", "h36m") == 54 * 54 + 54


def test_a_family_name_is_registered_once(linear_family):
    with pytest.raises(ValueError, match="registered already"):
        registry.register(LINEAR)
    with pytest.raises(ValueError, match="unknown model family 'nope'"):
        RunConfig("h36m", "walking", 10, family="nope").model


def test_every_built_in_family_keeps_the_contract():
    for family in registry.FAMILIES.values():
        family.check()  # raises, naming the family and what it lacks


@dataclass(frozen=True)
class PlainConfig:  # not a ModelConfig
    observed: int = 10


class NoOptimizer(LinearForecaster):
    configure_optimizer = None


def _linear(**changes):
    return dataclasses.replace(LINEAR, **{"name": "linear2", **changes})


@pytest.mark.parametrize("family,why", [
    (_linear(name="two words"), "must be an identifier"),
    (_linear(variants={}), "no variants"),
    (_linear(official_iterations=0), "official_iterations must be a positive int"),
    (_linear(variants={"plain": PlainConfig()}), "'plain' is not a ModelConfig dataclass"),
    (_linear(streams={"sampler": 0, "weights": 2}), "no stream for dropout, noise"),
    (_linear(build=lambda b: NoOptimizer(b.config, dims(b.dataset), b.generator)), "no configure_optimizer"),
])
def test_a_family_that_breaks_the_contract_is_refused_when_it_is_added(family, why):
    with pytest.raises(ValueError, match=why):
        registry.register(family)
    assert family.name not in registry.FAMILIES



def test_a_family_in_one_file_and_one_registry_line_reaches_train_plan_and_the_benchmark(
        monkeypatch, tmp_path, synthetic_root, capsys):
    """Its learning-curve job (``Family.curve``) is a table of ``train``: priced by
    ``--plan`` (no speed measured for it), trained and recorded by ``train --tables``, and
    timed by the benchmark, which reads the registry."""
    family = dataclasses.replace(LINEAR, curve=CurveRun("08", "h36m", "walking", 10))
    monkeypatch.setitem(registry.FAMILIES, family.name, family)  # the registry line
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path / "cache"))
    args = ["train", "--profile", "smoke", "--data", str(synthetic_root), "--out", str(tmp_path / "out"),
            "--tables", "linear_curve", "--jobs", "1"]
    assert main(args + ["--plan", "--format", "csv"]) == 0
    plan = pd.read_csv(io.StringIO(capsys.readouterr().out)).set_index("table")
    assert plan.loc["linear_curve", "runs"] == 1 and plan.loc["linear_curve", "to train"] == 8
    assert "speed not measured: linear" in plan.loc["linear_curve", "note"]
    assert main(args) == 0
    run = RunConfig("h36m", "walking", 10, family="linear", variant="linear", holdout=True)
    did = data_id(synthetic_root)
    assert snapshot_path(run, did, 8).is_file()  # its official budget: no profile lists it
    assert (tmp_path / "out" / "store" / "smoke" / f"{run.key(did)}.npz").is_file()  # its record
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        import train_speed
    finally:
        sys.path.pop(0)
    assert "linear" in train_speed.FAMILIES
    cases, name = train_speed.library("linear")
    k, step = cases(10, 16)[name]
    assert k == 1 and np.isfinite(float(step().detach()))
