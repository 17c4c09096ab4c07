"""Turning a notebook's evaluations into ledger rows (reporting/claims.py): the gap on both
protocols, each side's margin over zero-velocity, and the paper's own difference.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from skelrepro.eval.compare import Side, gap, level
from skelrepro.reporting import claims as ledger
from skelrepro.reporting import paper as paper_numbers
from skelrepro.reporting.tables import write_frame


@dataclass(frozen=True)
class Method:
    """One side of a comparison: its name here, its name in the paper, its budget, and its
    evaluations per protocol (``{"srnn8": Side, "win256": Side}``)."""
    name: str
    paper: str | None
    budget: str
    sides: dict[str, Side]


def paper_gap(table: str, dataset: str, better: str | None, worse: str | None,
              actions: list[str], metric: str | tuple[str, ...]) -> tuple[float, str]:
    """The paper's worse - better: over our actions where it prints each of them, else over
    its printed averages (all its actions); NaN where it prints neither. A tuple of
    metrics (Table 2's horizons) is averaged."""
    if better is None or worse is None:
        return np.nan, ""
    look = lambda method, action: printed_number(table, dataset, method, action, metric)  # noqa: E731
    pairs = [(look(better, a), look(worse, a)) for a in actions]
    if actions and all(b is not None and w is not None for b, w in pairs):
        return float(np.mean([w - b for b, w in pairs])), f"our {len(actions)} actions"
    b, w = look(better, "average"), look(worse, "average")
    if b is not None and w is not None:
        return w - b, "printed averages, all actions"
    return np.nan, ""


def compare(claim: str, table: str, dataset: str, metric: str, better: Method, worse: Method,
            zero: dict[str, Side], notebook: str, frames=None, paper_metric=None,
            actions: tuple[str, ...] | None = None, why: str = "", kind: str = "beats",
            paper_note: str = "", real_data: bool = True) -> dict:
    """One ledger row for ``dataset`` (and ``actions``, or all): each protocol's sides
    restricted to them. ``why``: the row cannot be measured here (it says why); ``kind``:
    what the paper claims (compare.KINDS); ``paper_note``: a caveat on the paper's numbers;
    ``real_data``: False on the synthetic data, where the paper's numbers mean nothing."""
    pick = lambda s: {k: v for k, v in s.items()  # noqa: E731
                      if k[0] == dataset and (actions is None or k[1] in actions)}
    gaps, ahead = {}, (np.nan, np.nan)
    if not why:
        for protocol in ("srnn8", "win256"):
            if protocol in better.sides and protocol in worse.sides:
                gaps[protocol] = gap(pick(better.sides[protocol]), pick(worse.sides[protocol]), frames)
        if "win256" in zero:
            z = pick(zero["win256"])
            ahead = tuple(gap(pick(m.sides["win256"]), z, frames)["difference"] if "win256" in m.sides
                          else np.nan for m in (better, worse))
    common = sorted({a for _, a in pick(better.sides.get("srnn8", {}))}
                    & {a for _, a in pick(worse.sides.get("srnn8", {}))}) or list(actions or ())
    paper_table = table.lower().replace(" ", "").replace("(", "").replace(")", "")
    pdiff, over = (paper_gap(paper_table, dataset, better.paper, worse.paper, common, paper_metric or metric)
                   if real_data else (np.nan, ""))
    margin = np.nan if why or not real_data else paper_margin(paper_table, dataset, better.paper, common, paper_metric or metric,
                                             {k: v for k, v in zero.get("srnn8", {}).items()
                                              if k[0] == dataset and k[1] in common}, frames)
    return ledger.row(claim, table, dataset, metric, better.name, worse.name,
                      paper_difference=pdiff, paper_over="; ".join(filter(None, (over, paper_note))),
                      srnn8=gaps.get("srnn8"), win256=gaps.get("win256"),
                      budgets=(better.budget, worse.budget), ahead=ahead, notebook=notebook,
                      why=why, kind=kind, paper_margin=margin)


def paper_margin(table: str, dataset: str, method: str | None, actions: list[str],
                 metric: str | tuple[str, ...], zero_srnn8: Side, frames=None) -> float:
    """How far the paper's ``method`` is ahead of zero-velocity: zero-velocity's error on the
    paper's own 8 windows of ``actions`` (it trains nothing: the paper's data give the same)
    minus the paper's printed error there. NaN where the paper prints no number for one of
    them."""
    if method is None or not actions or len(zero_srnn8) != len(actions):
        return np.nan
    printed = [printed_number(table, dataset, method, a, metric) for a in actions]
    if any(v is None for v in printed):
        return np.nan
    return level(zero_srnn8, frames) - float(np.mean(printed))


def printed_number(table: str, dataset: str, method: str, action: str, metric: str | tuple[str, ...]) -> float | None:
    """The paper's number for ``method`` on ``action`` (a tuple of metrics: their mean);
    None where it prints none."""
    values = [paper_numbers.lookup(table, dataset, method, action, m)
              for m in ((metric,) if isinstance(metric, str) else metric)]
    return None if any(v is None for v in values) else float(np.mean(values))


def publish(ctx, notebook: str, rows: list[dict]) -> pd.DataFrame:
    """Write a notebook's rows as ``tables/claims_<notebook>``."""
    df = ledger.frame(rows)
    write_frame(df, f"claims_{notebook}", ctx.out_dir, ctx.provenance(f"claims_{notebook}"))
    return df


def closing(df: pd.DataFrame, notebook: str, elsewhere: str = "") -> str:
    """A notebook's closing cell, as Markdown: its rows, then one sentence each."""
    if df.empty:
        return f"**What held.** Notebook {notebook} measures none of the paper's comparisons. {elsewhere}".strip()
    head = (f"**What held.** Of the paper's comparisons this notebook draws, {ledger.counted(df)} "
            f"(256 windows, 95% window bootstrap, every seed; the rule: docs/claims.md). {elsewhere}").strip()
    return "\n".join([head, "", ledger.markdown_grid(ledger.view(df)), ""]
                     + [f"- {ledger.sentence(r)}" for r in df.itertuples()])
