"""How the tables name methods: every display name of ours, in one place.

A label is what a notebook module calls a component (a key of its plan); the display
name is the row's ``method`` in a table, marked "(ours)" wherever the paper has a row of
the same name, so the two are never confused.
"""
from __future__ import annotations

from skelrepro.training.runs import POOLED, RunConfig

ZERO_VELOCITY = "zero-velocity"
METHOD = "SkelNet (ours)"  # the headline SkelNet
PER_ACTION = "SkelNet per-action (ours)"  # CMU models trained on one action each
NEAREST = "nearest neighbour (ours)"

# notebook 04: Skel-TNet's components and ablations (plan.SKELTNET labels)
SKELTNET_AVERAGE = "w/o M"  # Table 6: the two components averaged, nothing trained
SKELTNET = {"SkelNet": METHOD, "Skel-TNet": "Skel-TNet (ours)", "C-RNN": "C-RNN (ours)",
            "spatial": "spatial SkelNet, long prior (ours)",
            "C-RNN (sampling-based loss)": "C-RNN, sampling-based loss (ours)",
            "w/o T": "w/o T (ours)", "w/o S": "w/o S (ours)", SKELTNET_AVERAGE: "w/o M (ours)",
            "official flattening": "Skel-TNet, the official code's flattening (ours)"}
# notebooks 08, 09: the trained baselines (plan.BASELINES labels)
BASELINES = {"RRNN": "RRNN, Residual (SA) (ours)", "CSS": "CSS (ours)"}


def method_of(run: RunConfig) -> str:
    """Headline regime -> METHOD; CMU per-action models get their own, labelled rows."""
    return PER_ACTION if run.dataset == "cmu" and run.action != POOLED else METHOD
