"""Profiles: how much work a regeneration does. They change budgets and data, never code.

- ``smoke``: the embedded synthetic data, a few iterations: seconds, for CI and a first look.
- ``cpu``: the real data, every evaluable action, half the paper's budget: about 1.5-2 h of
  training on a 2-core machine (snapshots of the same runs the paper budget continues).
- ``paper``: the real data at the paper's budget (30,000 iterations).
"""
from __future__ import annotations

from dataclasses import dataclass

from .runs import PAPER_ITERATIONS


@dataclass(frozen=True)
class Profile:
    name: str
    synthetic: bool  # use the generated dataset instead of a user's folder
    iterations: int  # SkelNet iterations reported (a snapshot of the run)
    seeds: tuple[int, ...]
    protocols: tuple[str, ...]  # test protocols reported
    snapshots: tuple[int, ...] = ()  # extra snapshots kept while training


PROFILES = {
    "smoke": Profile("smoke", True, 60, (0,), ("srnn8", "win256")),
    "cpu": Profile("cpu", False, 15_000, (0,), ("srnn8", "win256"),
                   snapshots=(5_000, 10_000, 15_000)),
    "paper": Profile("paper", False, PAPER_ITERATIONS, (0,), ("srnn8", "win256"),
                     snapshots=(5_000, 10_000, 15_000, 20_000, 25_000)),
}


def get_profile(name: str) -> Profile:
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown profile {name!r}; known: {', '.join(PROFILES)}") from None
