"""Display names of our methods in the tables, in one place.
"""
from __future__ import annotations

from skelrepro.training.runs import POOLED, RunConfig


# ---------------------------------------------------------------- SkelNet tables
METHOD = "SkelNet (ours)"
PER_ACTION = "SkelNet per-action (ours)"  # CMU models trained on one action each


def method_of(run: RunConfig) -> str:
    """Headline regime -> METHOD; CMU per-action models get their own, labelled rows."""
    return PER_ACTION if run.dataset == "cmu" and run.action != POOLED else METHOD
