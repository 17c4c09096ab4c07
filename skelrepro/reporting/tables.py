"""Results as tidy rows, beside the paper's numbers, written as CSV + Markdown + provenance.

Long form: one row per (dataset, protocol, method, action, metric). The paper's numbers
follow one convention, in two labelled columns:

- ``paper_published``: a number exactly as the paper prints it (an action's value, or an
  average over the paper's full action list);
- ``paper_our_actions``: on the average/std rows, the paper's per-action numbers
  aggregated over *our* evaluable actions (empty where the paper prints no per-action
  numbers).

``delta`` compares like with like: an action's value against its published number, an
average against ``paper_our_actions``. A table whose paper prints only averages (Tables
3, 4, 6) gets no delta on them: they are over the paper's full action list, and shown,
never subtracted.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from skelrepro.eval.metrics import table_aggregate
from skelrepro.reporting import paper as paper_numbers

COLUMNS = ["dataset", "protocol", "method", "action", "metric", "value", "paper_published",
           "paper_our_actions", "delta", "t_out", "n_windows", "note"]
PAPER_COLUMNS_NOTE = ("Paper columns: the number the paper prints (an action's value or its "
                      "all-action average), and on average/std rows the paper's per-action "
                      "numbers over our actions; delta compares our value with the latter "
                      "(like with like), and an action's value with its published number.")
AGGREGATES = ("average", "std")
ZV = "zero-velocity"  # the name every zero-velocity row starts with (reporting/names.py)
CMU_HORIZON_NOTE = ("CMU horizons are frames, labelled as the papers do (frame t = (t + 1) x 40 ms, "
                    "25 fps); the files play faster than that (step periods in "
                    "results/tables/frame_rate.md, notebook 01), so CMU 'ms' labels are nominal.")


def summary_rows(dataset: str, protocol: str, method: str, action: str, summary: dict,
                 t_out: int, n_windows: int, metrics: tuple[str, ...] | None = None,
                 note: str = "") -> list[dict]:
    keys = metrics or tuple(summary)
    return [dict(dataset=dataset, protocol=protocol, method=method, action=action, metric=m,
                 value=summary[m], t_out=t_out, n_windows=n_windows, note=note) for m in keys]


def with_aggregates(rows: list[dict]) -> pd.DataFrame:
    """Append mean and sample std over actions for every (dataset, protocol, method, metric)."""
    df = pd.DataFrame(rows)
    extra = []
    for key, grp in df.groupby(["dataset", "protocol", "method", "metric", "t_out"], sort=False):
        grp = grp[~grp["action"].isin(AGGREGATES) & grp["value"].notna()]
        if len(grp) < 2:
            continue
        mean, std = table_aggregate(grp["value"].tolist())
        base = dict(zip(["dataset", "protocol", "method", "metric", "t_out"], key))
        note = f"over {len(grp)} actions: {', '.join(grp['action'])}"
        extra.append({**base, "action": "average", "value": mean, "n_windows": grp["n_windows"].sum(), "note": note})
        extra.append({**base, "action": "std", "value": std, "n_windows": grp["n_windows"].sum(), "note": note})
    return pd.concat([df, pd.DataFrame(extra)], ignore_index=True) if extra else df


def attach_paper(df: pd.DataFrame, table: str, methods: dict[str, str],
                 real_data: bool = True) -> pd.DataFrame:
    """Fill the paper columns from paper.py; ``methods`` maps our method name to the paper's.

    Only the srnn8 protocol on the real data is comparable to the papers (256-window rows
    and synthetic data get none).
    """
    df = df.copy()

    def published(row):
        if not real_data or row["protocol"] != "srnn8" or row["method"] not in methods:
            return np.nan
        v = paper_numbers.lookup(table, row["dataset"], methods[row["method"]], row["action"], row["metric"])
        return np.nan if v is None else v

    df["paper_published"] = [published(r) for _, r in df.iterrows()]
    df["paper_our_actions"] = np.nan
    for _, grp in df.groupby(["dataset", "protocol", "method", "metric", "t_out"], sort=False):
        actions = grp[~grp["action"].isin(AGGREGATES) & grp["value"].notna()]
        if len(actions) < 2 or actions["paper_published"].isna().any():
            continue
        mean, std = table_aggregate(actions["paper_published"].tolist())
        for name, v in (("average", mean), ("std", std)):
            df.loc[grp.index[grp["action"] == name], "paper_our_actions"] = v
    aggregate = df["action"].isin(AGGREGATES)
    df["delta"] = df["value"] - df["paper_published"].where(~aggregate, df["paper_our_actions"])
    for col in COLUMNS:
        if col not in df:
            df[col] = "" if col == "note" else np.nan
    df["note"] = df["note"].fillna("")
    return df[COLUMNS + [c for c in df.columns if c not in COLUMNS]]


def main_rows(df: pd.DataFrame) -> pd.DataFrame:
    """The rows a table shows: a multi-seed table's per-seed rows (``seed`` = 0, 1, ...)
    left out; its mean rows (``seed`` = "mean", their spread in ``seed_sd``), its rows of one
    seed ("seed N") and zero-velocity's ("no training") kept."""
    if "seed" not in df:
        return df
    return df[~df["seed"].astype(str).str.fullmatch(r"\d+")]


def paper_cell(value: float, published: float, our_actions: float, aggregate: bool,
               seed_sd: float = np.nan) -> str:
    """'ours (paper)'. An action: its printed number. An average/std: the paper over our
    actions, then the printed all-action one ('1.187 (1.15; printed 1.17)'), or the printed
    one alone where the paper has no per-action numbers ('1.187 (printed 1.17)'). A mean
    over seeds carries its seed sd ('1.187 ± 0.012 (1.15)')."""
    text = "n/a" if pd.isna(value) else f"{value:.3f}"
    if not pd.isna(value) and not pd.isna(seed_sd):
        text += f" ± {seed_sd:.3f}"
    if not aggregate:
        return text + ("" if pd.isna(published) else f" ({published:.2f})")
    parts = ([] if pd.isna(our_actions) else [f"{our_actions:.2f}"]) + \
            ([] if pd.isna(published) else [f"printed {published:.2f}"])
    return text + (f" ({'; '.join(parts)})" if parts else "")


def behind_zero_velocity(grp: pd.DataFrame) -> dict[tuple[str, str], tuple[float, float]]:
    """(method, metric) -> (its average, zero-velocity's over the same actions) for every
    method of one (dataset, protocol, horizon) whose average over actions is not below
    zero-velocity's: a model that has not learned enough at its budget for its row to be
    read as a reproduction. A method that covers fewer actions (CMU's per-action models) is
    held against zero-velocity on its own actions only."""
    values = {(r.method, r.metric, r.action): r.value for r in grp.itertuples()
              if r.action not in AGGREGATES and pd.notna(r.value)}
    avg = grp[grp["action"] == "average"]
    references = {r.method for r in avg.itertuples() if str(r.method).startswith(ZV)}
    out = {}
    for r in avg.itertuples():
        if str(r.method).startswith(ZV) or pd.isna(r.value):
            continue
        ref = reference_of(r.method, references)
        zero = [values.get((ref, r.metric, a)) for (m, k, a) in values if (m, k) == (r.method, r.metric)]
        if ref is None or not zero or None in zero:
            continue
        z = float(np.mean(zero))
        if r.value >= z:
            out[(r.method, r.metric)] = (r.value, z)
    return out


def reference_of(method: str, references: set[str]) -> str | None:
    """The zero-velocity row a method is read against: the one its qualifier names
    ('SkelNet (ours, value read as variance)' -> 'zero-velocity (value read as variance)'),
    else the only one, else the plain one."""
    named = [z for z in references if z != ZV and z[len(ZV):].strip(" ()") in method]
    if named:
        return named[0]
    if len(references) == 1:
        return next(iter(references))
    return ZV if ZV in references else None


def to_markdown(df: pd.DataFrame, title: str) -> str:
    """One table per (dataset, protocol, horizon): actions x (method, metric), 'ours (paper)'."""
    out = [f"# {title}", ""]
    seeded = "seed_sd" in df and df["seed_sd"].notna().any()
    df = main_rows(df)
    for (dataset, protocol, t_out), grp in df.groupby(["dataset", "protocol", "t_out"], sort=False):
        columns = list(dict.fromkeys(zip(grp["method"], grp["metric"])))
        methods = {m for m, _ in columns}
        metrics = {k for _, k in columns}
        header = [k if len(methods) == 1 else m if len(metrics) == 1 else f"{m} {k}" for m, k in columns]
        cells = {(r.action, r.method, r.metric): paper_cell(r.value, r.paper_published, r.paper_our_actions,
                                                          r.action in AGGREGATES, getattr(r, "seed_sd", np.nan))
                 for r in grp.itertuples()}
        out += [f"## {dataset} · {protocol} · T={int(t_out)}" + (f" · {next(iter(methods))}" if len(methods) == 1 else ""),
                "", "| action | " + " | ".join(header) + " |", "|---|" + "---|" * len(columns)]
        for action in dict.fromkeys(grp["action"]):
            out.append(f"| {action} | " + " | ".join(cells.get((action, m, k), "") for m, k in columns) + " |")
        notes = dict.fromkeys(f"{r.method}: {r.note}" for r in grp.itertuples()
                              if r.note and not r.note.startswith("over "))
        for (method, metric), (v, z) in behind_zero_velocity(grp).items():
            notes[f"**{method} is not ahead of zero-velocity** ({metric} average {v:.3f} against "
                  f"{z:.3f} on the same actions): at this budget it has not learned enough to be "
                  "read as a reproduction."] = None
        if dataset == "cmu":
            notes[CMU_HORIZON_NOTE] = None
        out += [""] + [f"- {n}" for n in notes] + ([""] if notes else [])
    out.append("Values: ours (paper), Euler-angle error in radians; the paper's numbers only for "
               "srnn8 on the real data. average/std: over the actions listed (sample std); in "
               "brackets the paper's per-action numbers over the same actions, and 'printed' the "
               "average the paper prints (over all its actions), which is not compared with ours."
               + (" Where a row was trained with several seeds, the cell is the mean over the seeds "
                  "± their sample std (the CSV keeps each seed's row)." if seeded else ""))
    return "\n".join(out) + "\n"


def write_table(df: pd.DataFrame, name: str, out_dir: str | Path, provenance: dict,
                title: str | None = None, footer: str = "") -> Path:
    """Write ``tables/<name>.csv``, ``.md`` (``footer`` appended) and ``.provenance.json``
    (each atomically)."""
    folder = Path(out_dir) / "tables"
    folder.mkdir(parents=True, exist_ok=True)
    csv_path = folder / f"{name}.csv"
    _atomic_text(csv_path, df.to_csv(index=False, float_format="%.6f"))
    md = to_markdown(df, title or name) + (f"\n{footer.strip()}\n" if footer else "")
    md += "\nProvenance: " + ", ".join(f"{k}={v}" for k, v in provenance.items()
                                       if k in ("commit", "profile", "data", "wall_s")) + "\n"
    _atomic_text(folder / f"{name}.md", md)
    _atomic_text(folder / f"{name}.provenance.json", json.dumps(provenance, indent=2, default=str))
    return csv_path


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def wide(df: pd.DataFrame, dataset: str, protocol: str = "srnn8", with_paper: bool = True) -> pd.DataFrame:
    """Display view: actions x (method, metric), rounded; paper values in brackets."""
    df = main_rows(df)
    sel = df[(df["dataset"] == dataset) & (df["protocol"] == protocol)].copy()
    sel["cell"] = [paper_cell(r.value, r.paper_published, r.paper_our_actions, r.action in AGGREGATES,
                              getattr(r, "seed_sd", np.nan))
                   if with_paper else f"{r.value:.3f}" for r in sel.itertuples()]
    out = sel.pivot_table(index="action", columns=["method", "metric"], values="cell",
                          aggfunc="first", sort=False)
    behind = behind_zero_velocity(sel)
    if behind:  # said in the table itself, so no one reads such a column as a reproduction
        out.loc["ahead of zero-velocity?"] = ["NO" if c in behind else "" for c in out.columns]
    return out


def average_view(df: pd.DataFrame, index: tuple[str, ...] = ("method",)) -> pd.DataFrame:
    """Display view of the ``average`` rows, 'ours (paper)': ``index`` down, the rest of
    (dataset, method, protocol, metric) across; the compact form of Tables 3 and 4."""
    sel = main_rows(df)
    sel = sel[sel["action"] == "average"].copy()
    sel["cell"] = [paper_cell(r.value, r.paper_published, r.paper_our_actions, True, getattr(r, "seed_sd", np.nan))
                   for r in sel.itertuples()]
    columns = [c for c in ("dataset", "method", "protocol", "metric") if c not in index]
    return sel.pivot_table(index=list(index), columns=columns, values="cell", aggfunc="first",
                           sort=False)


def write_frame(df: pd.DataFrame, name: str, out_dir: str | Path, provenance: dict,
                title: str | None = None, markdown: str | None = None) -> Path:
    """Any other table (claims, diagnostics): CSV, a plain Markdown grid (or ``markdown``)
    and provenance."""
    folder = Path(out_dir) / "tables"
    folder.mkdir(parents=True, exist_ok=True)
    csv_path = folder / f"{name}.csv"
    _atomic_text(csv_path, df.to_csv(index=False, float_format="%.6f"))
    fmt = lambda v: f"{v:.3f}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = [f"# {title or name}", "", "| " + " | ".join(map(str, df.columns)) + " |",
             "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    if markdown is not None:
        lines = [markdown.rstrip("\n")]
    lines += ["", "Provenance: " + ", ".join(f"{k}={v}" for k, v in provenance.items()
                                            if k in ("commit", "profile", "data", "wall_s"))]
    _atomic_text(folder / f"{name}.md", "\n".join(lines) + "\n")
    _atomic_text(folder / f"{name}.provenance.json", json.dumps(provenance, indent=2, default=str))
    return csv_path
