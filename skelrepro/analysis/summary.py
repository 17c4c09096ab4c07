"""Notebook 06: every paper table in one place, from the tables the other notebooks wrote.

It trains and evaluates nothing: it reads ``<out_dir>/tables/*.csv``, so it shows what the
last regeneration produced (a table not yet regenerated is listed as missing). A *cell* is
one number the paper prints that we have measured on the same protocol (srnn8 on the real
data): an action's value, or a published average.
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from skelrepro.experiments.plan import LONG
from skelrepro.reporting import claims
from skelrepro.reporting.tables import (AGGREGATES, behind_zero_velocity, main_rows, paper_cell,
                                        write_frame)

# paper table -> the result tables that hold its rows (notebooks 02-05, 08, 09)
SOURCES = {
    "Table 1(a)": ("table1a", "table1a_skeltnet", "table1a_baselines", "table1_nearest"),
    "Table 1(b)": ("table1b", "table1b_skeltnet", "table1b_baselines", "table1_nearest"),
    "Table 2": ("table2", "table2_skeltnet", "table2_baselines"),
    "Table 3": ("table3",),
    "Table 4": ("table4", "table4_baselines"),
    "Table 5": ("table5",),
    "Table 6": ("table6",),
}
# a result table that holds both horizons (the nearest neighbour's) gives each its own
HORIZON = {"Table 1(a)": 25, "Table 1(b)": 10}
CLOSE = 0.05  # "within" threshold of the verdicts, in radians
# the figure colours a cell by its method; the ablation tables' rows are variants of one
GROUPS = {"Table 3": "SkelNet variants (Table 3)", "Table 6": "Skel-TNet ablations (Table 6)"}


def not_in_profile(profile) -> dict[str, str]:
    """The result tables ``profile`` writes none of, and why (so a summary does not call
    them missing)."""
    if LONG not in profile.skeltnet_horizons:
        return {"table1a_skeltnet": "Skel-TNet is trained long-term only by the paper profile"}
    return {}


def load(out_dir: str | Path, profile=None) -> tuple[dict[str, pd.DataFrame], list[str]]:
    """paper table -> its rows from every result table that exists (with ``profile`` given,
    only those it writes); and the missing ones."""
    folder = Path(out_dir) / "tables"
    found, missing = {}, []
    skip = not_in_profile(profile) if profile is not None else {}
    for table, names in SOURCES.items():
        frames = []
        for name in names:
            path = folder / f"{name}.csv"
            if name in skip:
                continue
            if path.is_file():
                df = main_rows(pd.read_csv(path)).assign(source=name)
                if table in HORIZON and "t_out" in df:
                    df = df[df["t_out"] == HORIZON[table]]
                frames.append(df)
            else:
                missing.append(name)
        if frames:
            found[table] = pd.concat(frames, ignore_index=True)
    return found, missing


def cells(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Every number the paper prints that we measured (one row each, tidy): an action's
    value or a printed average; ``behind_zero_velocity`` marks a method whose average is not
    below zero-velocity's in the same table section. ``paper`` is what ours is compared with, like with like
    (the printed number for an action; for an average, the paper's per-action numbers over
    our actions); a printed average over actions we do not all have has none (NaN). The
    standard deviation over actions is not a cell (it is not a result)."""
    keep = ["table", "dataset", "method", "group", "action", "metric", "value", "published",
            "paper", "delta", "behind_zero_velocity", "source"]
    out = []
    for table, df in tables.items():
        section = [c for c in ("dataset", "protocol", "t_out") if c in df]
        behind = {(*key, m, k) for key, grp in df.groupby(section, sort=False, dropna=False)
                  for m, k in behind_zero_velocity(grp)}
        sel = df[df["paper_published"].notna() & df["value"].notna() & (df["action"] != "std")]
        group = GROUPS.get(table)
        like = sel["paper_published"].where(sel["action"] != "average", sel["paper_our_actions"])
        flag = [(*(getattr(r, c) for c in section), r.method, r.metric) in behind for r in sel.itertuples()]
        out.append(sel.assign(table=table, group=group if group else sel["method"],
                              published=sel["paper_published"], paper=like, behind_zero_velocity=flag))
    if not out:
        return pd.DataFrame(columns=keep)
    return pd.concat(out, ignore_index=True)[keep].drop_duplicates(["table", "dataset", "method", "action", "metric"])


def verdicts(c: pd.DataFrame) -> pd.DataFrame:
    """Closeness to the paper (not its claims: those are the ledger's), per table, dataset
    and method: the published cells we measured, how many of them compare like with like,
    their mean |ours - paper|, the share within CLOSE and the mean signed difference
    (> 0: ours is worse)."""
    if c.empty:
        return pd.DataFrame()
    g = c.assign(abs_delta=c["delta"].abs(), close=(c["delta"].abs() <= CLOSE).where(c["delta"].notna()))
    return g.groupby(["table", "dataset", "method"], sort=False).agg(
        published_cells=("published", "size"), compared=("delta", "count"),
        mean_abs_delta=("abs_delta", "mean"), within=("close", "mean"),
        mean_delta=("delta", "mean")).reset_index()


def verdict_text(c: pd.DataFrame) -> str:
    """One line per table and dataset over its compared cells: how close, and on which side."""
    if c.empty:
        return "No table with published numbers has been regenerated yet."
    lines = []
    for (table, dataset), grp in c.groupby(["table", "dataset"], sort=False):
        d = grp["delta"].dropna()
        head = f"- {table}, {dataset}: {len(grp)} published cells over {grp['method'].nunique()} rows"
        if d.empty:
            lines.append(f"{head}; none compares like with like (the paper prints averages over "
                         "actions we do not all have).")
            continue
        lines.append(f"{head}, {len(d)} compared like with like; mean |ours - paper| {d.abs().mean():.3f}; "
                     f"{(d.abs() <= CLOSE).mean():.0%} within {CLOSE}; ours above the paper in "
                     f"{(d > 0).sum()} of {len(d)}.")
    return "\n".join(lines)


def paper_layout(df: pd.DataFrame, dataset: str, protocol: str = "srnn8") -> pd.DataFrame:
    """A table as the paper prints it: methods as rows, (metric, action) as columns, ours
    and the paper's number in each cell as 'ours (paper)'."""
    sel = df[(df["dataset"] == dataset) & (df["protocol"] == protocol)]
    text = ["–" if pd.isna(r.value) else paper_cell(r.value, r.paper_published, r.paper_our_actions,
                                                     r.action in AGGREGATES, getattr(r, "seed_sd", float("nan")))
            for r in sel.itertuples()]
    sel = sel.assign(cell=text)
    wide = sel.pivot_table(index="method", columns=["metric", "action"], values="cell",
                           aggfunc="first", sort=False)
    first = [c for c in wide.columns if c[1] in AGGREGATES]  # the averages first
    return wide[first + [c for c in wide.columns if c not in first]].fillna("")


def write_ledger(ctx) -> pd.DataFrame:
    """The claims ledger from every notebook's ``claims_<NN>`` table as ``claims.csv``, and
    the one page of every claim of the catalogue as ``claims.md`` (reporting.claims.page)."""
    df = claims.gather(ctx.out_dir)
    write_frame(df, "claims", ctx.out_dir, ctx.provenance("claims"),
                markdown=claims.page_markdown(claims.page(df)))
    return df
