"""Table rows from evaluations, shared by the notebook modules: the rows of a list of
methods, the paper's Tables 1 and 2 built from them, and the note that says at what
budget a family was read."""
from __future__ import annotations

from typing import Callable

import pandas as pd

from skelrepro.eval.metrics import LONG_METRICS, SHORT_METRICS, TABLE2_METRICS
from skelrepro.experiments.plan import SHORT, TABLE2_ACTIONS
from skelrepro.experiments.profiles import Profile
from skelrepro.models.registry import get_family
from skelrepro.reporting.tables import attach_paper, summary_rows, with_aggregates

LAST_MODEL = "last model (no test-set selection)"


def regime_note(pooled: bool) -> str:
    """How a SkelNet row was trained: one pooled model, or one model per action."""
    return ("one model on all actions, pooled stats" if pooled
            else "one model per action, per-action stats")


def study_seed_note(profile: Profile) -> str:
    """"seed 0": the one seed every table but the headline ones trains (Profile.study_seeds),
    said in each row's note, since a table's provenance speaks for the whole profile."""
    (seed,) = profile.study_seeds
    return f"seed {seed}"


def iterations_note(profile: Profile, family: str) -> str:
    """"2,000 iterations (official 15,000)": the budget read, beside the official code's."""
    return (f"{profile.budget(family):,} iterations "
            f"(official {get_family(family).official_iterations:,})")


def method_rows(evals: dict, protocol: str, labels: tuple[str, ...], t_out: int,
                metrics: tuple[str, ...], names: dict[str, str], note: Callable[[str], str],
                actions: tuple[str, ...] | None = None) -> list[dict]:
    """The rows of ``labels``, in that order (a table's methods in the paper's row order),
    from ``evals`` {(label, dataset, action, t_out): Evaluation} at ``t_out``, on ``actions``
    or every action; each named ``names.get(label, label)``, with ``note(label)``."""
    rows = []
    for label in labels:
        for (key, dataset, action, t), ev in evals.items():
            if key == label and t == t_out and (actions is None or action in actions):
                rows += summary_rows(dataset, protocol, names.get(label, label), action, ev.summary(),
                                     t_out, len(ev.windows), metrics, note=note(label))
    return rows


def horizon_table(evals: dict[str, dict], t_out: int, rows_of: Callable, names: dict[str, str],
                  synthetic: bool) -> pd.DataFrame:
    """Table 1(b) (T = 10) or 1(a) (T = 25) of some methods, per action, with averages and
    the paper beside. ``evals``: protocol -> evaluations; ``rows_of(evals, protocol, t_out,
    metrics)`` their rows; ``names``: our display names -> the paper's."""
    metrics = SHORT_METRICS if t_out == SHORT else LONG_METRICS
    rows = [r for protocol, ev in evals.items() for r in rows_of(ev, protocol, t_out, metrics)]
    return attach_paper(with_aggregates(rows), "table1b" if t_out == SHORT else "table1a", names,
                        real_data=not synthetic)


def table2(evals: dict[str, dict], rows_of: Callable, names: dict[str, str],
           synthetic: bool) -> pd.DataFrame:
    """Table 2 of some methods: H3.6M Euler error at 80-400 ms on its three actions (those
    evaluable); arguments as :func:`horizon_table`'s, ``rows_of`` taking the actions too."""
    rows = [r for protocol, ev in evals.items()
            for r in rows_of(ev, protocol, SHORT, TABLE2_METRICS, TABLE2_ACTIONS)
            if r["dataset"] == "h36m"]
    return attach_paper(pd.DataFrame(rows), "table2", names, real_data=not synthetic)


def skeltnet_budget_note(p: Profile) -> str:
    """How the Skel-TNet rows and their components were trained, in one note."""
    return (f"one model per action (CMU: one on all actions, pooled stats); C-RNN "
            f"{iterations_note(p, 'crnn')}, Merging {p.budget('merging'):,}, "
            f"SkelNet {p.budget('skelnet'):,}; {p.name} profile; {LAST_MODEL}; {study_seed_note(p)}")
