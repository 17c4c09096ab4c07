"""The claims ledger: one row per comparison the paper draws, with its verdict here.

Each notebook writes the comparisons it can measure as ``tables/claims_<NN>.csv`` (rows
built by ``row``); the summary notebook gathers them into ``tables/claims.csv`` from the
tables alone, and sets every claim of the catalogue beside them in ``tables/claims.md``
(``page``): the README's "claims at a glance" is generated from the two.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skelrepro.data.io import DataError
from skelrepro.eval.compare import KINDS, VERDICTS, readings_disagree, verdict

COLUMNS = ["claim", "kind", "table", "dataset", "metric", "better", "worse", "paper_difference", "paper_over",
           "ours_8", "ours_256", "ci_low", "ci_high", "seeds", "seed_sd", "seed_min", "seed_max",
           "budget_better", "budget_worse", "better_ahead_of_zv", "worse_ahead_of_zv", "paper_margin",
           "seed_spread", "spread_source", "actions", "verdict", "why", "readings_disagree", "notebook"]
README_BEGIN, README_END = "<!-- claims:begin -->", "<!-- claims:end -->"


CATALOGUE = Path(__file__).with_name("claims_catalogue.csv")
CATALOGUE_COLUMNS = ["id", "section", "quote", "kind", "dataset", "metric", "side_a", "side_b",
                     "condition", "paper_a", "paper_b", "note", "ledger", "unmeasured"]


def catalogue(path: str | Path = CATALOGUE) -> pd.DataFrame:
    """Every comparison the paper draws (docs/claims.md), checked as it is read."""
    path = Path(path)
    df = pd.read_csv(path, keep_default_na=False, dtype=str)
    problems = []
    if list(df.columns) != CATALOGUE_COLUMNS:
        problems.append(f"columns {list(df.columns)}, expected {CATALOGUE_COLUMNS}")
    else:
        if not df["id"].is_unique:
            problems.append(f"repeated ids {sorted(df.id[df.id.duplicated()])}")
        if bad := sorted(set(df["kind"]) - set(KINDS)):
            problems.append(f"kinds {bad} (known: {', '.join(KINDS)})")
        if bad := sorted(set(df["dataset"]) - {"h36m", "cmu", "both"}):
            problems.append(f"datasets {bad}")
        if bad := sorted(df.id[(df.ledger == "") == (df.unmeasured == "")]):
            problems.append(f"rows {bad} need either the ledger claim that measures them or why none does")
    if problems:
        raise DataError(f"{path}: " + "; ".join(problems))
    return df


def row(claim: str, table: str, dataset: str, metric: str, better: str, worse: str, *,
        paper_difference: float, paper_over: str, srnn8: dict | None, win256: dict | None,
        budgets: tuple[str, str], ahead: tuple[float, float], notebook: str, why: str = "",
        kind: str = "beats", paper_margin: float = np.nan, spread: tuple[float, str] | None = None) -> dict:
    """One ledger row, its verdict by compare.verdict. ``srnn8``/``win256``: compare.gap on
    each protocol (None: not measured); ``ahead``: how far each side is ahead of
    zero-velocity on 256 windows (zero-velocity's error minus the side's); ``paper_margin``:
    the better side's margin with the paper's error; ``spread``: the seed spread a one-seed
    row is weighed against, and its source; ``why``: the row cannot be measured here (it
    says why); ``kind``: what the paper claims (compare.KINDS)."""
    g = win256 or {}
    v, reason = ("not measured", why) if why else verdict(g, kind, margin=ahead[0], paper_margin=paper_margin,
                                                          spread=spread)
    d8 = (srnn8 or {}).get("difference", np.nan)
    return dict(claim=claim, kind=kind, table=table, dataset=dataset, metric=metric, better=better, worse=worse,
                paper_difference=paper_difference, paper_over=paper_over,
                ours_8=d8, ours_256=g.get("difference", np.nan),
                ci_low=g.get("ci_low", np.nan), ci_high=g.get("ci_high", np.nan),
                seeds=g.get("seeds", 0), seed_sd=g.get("seed_sd", np.nan),
                seed_min=g.get("seed_min", np.nan), seed_max=g.get("seed_max", np.nan),
                budget_better=budgets[0], budget_worse=budgets[1],
                better_ahead_of_zv=ahead[0], worse_ahead_of_zv=ahead[1], paper_margin=paper_margin,
                seed_spread=spread[0] if spread else np.nan, spread_source=spread[1] if spread else "",
                actions=g.get("actions", 0), verdict=v, why=reason,
                readings_disagree=readings_disagree(kind, v, d8), notebook=notebook)


def frame(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=COLUMNS)


def _num(v: float, fmt: str = "+.3f") -> str:
    return "–" if pd.isna(v) else format(v, fmt)


def _paper_name(label: str) -> str:
    """A side as the paper names it: our label less its "(ours)"."""
    return str(label).removesuffix(" (ours)")


def sentence(r) -> str:
    """One row in words."""
    paper = ("the paper draws it without a number for both sides" if pd.isna(r.paper_difference) else
             f"the paper has {_paper_name(r.worse)} {_num(r.paper_difference)} behind "
             f"{_paper_name(r.better)} ({r.paper_over})")
    if pd.isna(r.ours_256):
        ours = "we did not measure it"
    else:
        ours = (f"ours {_num(r.ours_256)} on 256 windows [{_num(r.ci_low)}, {_num(r.ci_high)}], "
                f"{_num(r.ours_8)} on the paper's 8")
        if r.seeds > 1:
            ours += f", seed sd {_num(r.seed_sd, '.3f')} over {int(r.seeds)} seeds"
    why = f" ({r.why})" if isinstance(r.why, str) and r.why else ""
    named = {"h36m": "H3.6M", "cmu": "CMU"}.get(r.dataset, r.dataset)
    where = "" if f"({named})" in r.claim else f" ({r.dataset})"  # a claim may name its dataset already
    return f"{r.claim}{where}: {paper}; {ours}. **{r.verdict}**{why}."


def gather(out_dir: str | Path) -> pd.DataFrame:
    """Every notebook's comparisons (``tables/claims_*.csv``), in notebook order."""
    paths = sorted((Path(out_dir) / "tables").glob("claims_[0-9][0-9].csv"))
    frames = []
    for path in paths:
        df = pd.read_csv(path, keep_default_na=True)
        if missing := [c for c in COLUMNS if c not in df]:
            raise DataError(f"{path}: no column {', '.join(missing)} (written by an older version); "
                            f"re-run notebook {path.stem[-2:]}")
        if not df.empty:
            frames.append(df)
    if not frames:
        return frame([])
    df = pd.concat(frames, ignore_index=True)
    df["why"] = df["why"].fillna("")
    df["spread_source"] = df["spread_source"].astype(object).fillna("")
    return df[COLUMNS]


def counts(ledger: pd.DataFrame) -> dict[str, int]:
    return {v: int((ledger["verdict"] == v).sum()) for v in VERDICTS}


def counted(ledger: pd.DataFrame) -> str:
    """The verdict counts in words: "3 hold, 1 is contradicted, 0 are unresolved, ..."."""
    c = counts(ledger)
    verb = lambda n: "is" if n == 1 else "are"  # noqa: E731
    return (f"{c['holds']} {'holds' if c['holds'] == 1 else 'hold'}, {c['contradicted']} {verb(c['contradicted'])} "
            f"contradicted, {c['unresolved']} {verb(c['unresolved'])} unresolved, {c['under-trained']} "
            f"{verb(c['under-trained'])} under-trained at this budget and {c['not measured']} "
            f"{verb(c['not measured'])} not measured")


def view(ledger: pd.DataFrame) -> pd.DataFrame:
    """The ledger for reading: signed differences to 3 decimals (the paper's too: an average
    of its 2-decimal numbers has a third), the budgets and zero-velocity margins kept."""
    out = ledger.copy()
    for col in ("paper_difference", "ours_8", "better_ahead_of_zv", "worse_ahead_of_zv", "paper_margin"):
        out[col] = [_num(v) for v in out[col]]
    out["seed_sd"] = [_num(v, ".3f") for v in out["seed_sd"]]
    out["256 windows [95%]"] = [f"{_num(d)} [{_num(lo)}, {_num(hi)}]" for d, lo, hi in
                               zip(out.ours_256, out.ci_low, out.ci_high)]
    keep = ["claim", "kind", "table", "dataset", "better", "worse", "paper_difference", "ours_8",
            "256 windows [95%]", "seed_sd", "budget_better", "budget_worse", "better_ahead_of_zv",
            "paper_margin", "worse_ahead_of_zv", "verdict", "why"]
    return out[keep]


PAGE_COLUMNS = ["section", "id", "quote", "kind", "dataset", "sides", "paper", "ours_8", "ours_256", "ci_low",
                "ci_high", "verdict", "why", "notebook"]


def page(ledger: pd.DataFrame, cat: pd.DataFrame | None = None) -> pd.DataFrame:
    """Every claim of the catalogue with its verdict: the ledger row that measures it
    (its ``ledger`` claim on its dataset), else "not measured" and why; then the ledger's
    rows that no catalogue entry names (so that nothing measured is left out)."""
    cat = catalogue() if cat is None else cat
    rows, used = [], set()
    for c in cat.itertuples():
        hit = ledger[(ledger.claim == c.ledger) & (ledger.dataset == c.dataset)] if c.ledger else ledger.iloc[:0]
        paper = f"{c.paper_a} vs {c.paper_b}" if c.paper_a and c.paper_b else ""
        base = dict(section=c.section, id=c.id, quote=c.quote, kind=c.kind, dataset=c.dataset,
                    sides=f"{c.side_a} vs {c.side_b}", paper=paper)
        if len(hit):
            r = hit.iloc[0]
            used.add((r.claim, r.dataset))
            rows.append({**base, "ours_8": r.ours_8, "ours_256": r.ours_256, "ci_low": r.ci_low,
                         "ci_high": r.ci_high, "verdict": r.verdict, "why": r.why, "notebook": r.notebook})
        else:
            why = c.unmeasured or f"its comparison ({c.ledger}) is not in this results folder's ledger yet"
            rows.append({**base, "verdict": "not measured", "why": why, "notebook": ""})
    for r in ledger.itertuples():
        if (r.claim, r.dataset) not in used:
            rows.append(dict(section=r.table, id="", quote=r.claim, kind=r.kind, dataset=r.dataset,
                             sides=f"{r.better} vs {r.worse}", paper="", ours_8=r.ours_8, ours_256=r.ours_256,
                             ci_low=r.ci_low, ci_high=r.ci_high, verdict=r.verdict, why=r.why,
                             notebook=r.notebook))
    return pd.DataFrame(rows, columns=PAGE_COLUMNS)


def page_markdown(claims_page: pd.DataFrame) -> str:
    """The one page a reader takes in: the counts, then each claim in the paper's order,
    grouped as the paper is, in a line: the paper's words, its numbers, ours, the verdict
    and why."""
    lines = ["# Every claim of the paper, judged", "",
             f"{len(claims_page)} claims: **{counted(claims_page)}**.", "",
             "Each line: the paper's words, its two numbers, ours (worse minus better in mean Euler "
             "error, radians: > 0 is the paper's order; 256 test windows with the 95% window-bootstrap "
             "interval, then the paper's 8 windows), the verdict and why. The rule, the glossary (MoF, "
             "srnn8 and win256, zero-velocity, the verdict words) and the catalogue: docs/claims.md. "
             "The ledger behind each measured line: `claims.csv`.", ""]
    for section, grp in claims_page.groupby("section", sort=False):
        lines += [f"## {section}", ""]
        for r in grp.itertuples():
            paper = f"; the paper: {r.paper}" if r.paper else ""
            ours = ("" if pd.isna(r.ours_256) else
                    f"; ours {_num(r.ours_256)} [{_num(r.ci_low)}, {_num(r.ci_high)}], {_num(r.ours_8)} on 8")
            why = f" ({r.why})" if isinstance(r.why, str) and r.why else ""
            lines.append(f"- “{r.quote}” ({r.dataset}, {r.sides}{paper}){ours}: **{r.verdict}**{why}.")
        lines.append("")
    return "\n".join(lines)


def markdown_grid(df: pd.DataFrame) -> str:
    """A whole frame as a Markdown table (nothing truncated)."""
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join("" if pd.isna(x) else str(x) for x in r) + " |" for r in df.itertuples(index=False)]
    return "\n".join(lines)


def glance(ledger: pd.DataFrame) -> str:
    """The README's block: the catalogue's verdict counts (page), then one line per measured
    claim of the ledger (its datasets)."""
    whole = page(ledger)
    lines = [README_BEGIN, "",
             f"{len(whole)} claims of the paper (`skelrepro/reporting/claims_catalogue.csv`): "
             f"**{counted(whole)}** ([`results/tables/claims.md`](results/tables/claims.md), one line each). "
             f"The {len(ledger)} comparisons measured here, on 256 test windows and across seeds:", "",
             "| claim | table | verdict per dataset |", "|---|---|---|"]
    for (claim, table), grp in ledger.groupby(["claim", "table"], sort=False):
        per = ", ".join(f"{r.dataset}: {r.verdict}" + (f" ({r.why})" if r.why else "") for r in grp.itertuples())
        lines.append(f"| {claim} | {table} | {per} |")
    return "\n".join(lines + ["", README_END])


def with_glance(readme: str, ledger: pd.DataFrame) -> str:
    """``readme`` with its claims block replaced by ``glance(ledger)``."""
    if README_BEGIN not in readme or README_END not in readme:
        raise ValueError(f"the README has no {README_BEGIN} ... {README_END} block")
    head, rest = readme.split(README_BEGIN, 1)
    _, tail = rest.split(README_END, 1)
    return head + glance(ledger) + tail
