"""The reader's pages hold no number that no committed table holds, and no dead link.

A number is looked up among every value of the tables its page cites, rounded to 0-3
decimals: a three-decimal number is a sharp check, a two-decimal one a loose one (most
such values occur somewhere in a large table)."""
import csv
import re
from pathlib import Path

import pytest

from skelrepro.reporting.provenance import REPO

RESULT_PAGES = [REPO / "README.md", *sorted((REPO / "docs" / "findings").glob("*.md"))]
ALL_PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
NUMBER = re.compile(r"(?<![\w.])[−-]?\d+\.\d{2,}(?!\w|\.\d)")  # a sentence may end after it
# configuration values the pages name (not results): the L2 weight of the CMU study's row
CONFIGURATION = {"0.0001"}
FENCED = re.compile(r"^```.*?^```", flags=re.M | re.S)  # a code block's "# ..." is no heading


def _numbers(path: Path) -> set[str]:
    """Every number a table or cost file holds, as written and rounded to 0-3 decimals."""
    text = path.read_text()
    if path.suffix == ".json":
        raw = re.findall(r"-?\d+(?:\.\d+)?", text)
    elif path.suffix == ".csv":
        raw = [t for row in csv.reader(text.splitlines()) for v in row for t in re.findall(r"-?\d+(?:\.\d+)?", v)]
    else:
        raw = re.findall(r"-?\d+(?:\.\d+)?", text)
    out = set()
    for t in raw:
        x = abs(float(t))
        out |= {f"{round(x, d):.{d}f}" for d in range(4)}
    return out


def _cited(page: Path) -> list[Path]:
    text = page.read_text()
    names = set(re.findall(r"results/tables/(\w+)\.(?:md|csv)", text))
    names |= set(re.findall(r"`(\w+)\.md`", text))
    files = [REPO / "results" / "tables" / f"{n}{s}" for n in names for s in (".md", ".csv")]
    files += sorted((REPO / "results" / "plans").glob("*.csv"))
    files.append(REPO / "skelrepro" / "experiments" / "speeds.json")
    return [f for f in files if f.is_file()]


@pytest.mark.parametrize("page", RESULT_PAGES, ids=lambda p: p.name)
def test_every_number_on_a_results_page_is_in_a_table_it_cites(page):
    held = set().union(*map(_numbers, _cited(page)))
    text = page.read_text().replace("Python 3.11", "Python")
    missing = [(i, t) for i, line in enumerate(text.splitlines(), 1) for t in NUMBER.findall(line)
               if t.replace("−", "").lstrip("-") not in held | CONFIGURATION]
    assert not missing, f"{page.relative_to(REPO)}: numbers no cited table holds (line, number): {missing}"


@pytest.mark.parametrize("page", ALL_PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_resolves(page):
    dead = []
    for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
        if re.match(r"[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        resolved = (page.parent / path).resolve() if path else page
        if not resolved.exists():
            dead.append(target)
        elif anchor and resolved.suffix == ".md":
            headings = {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
                        for h in re.findall(r"^#+ (.+)$", FENCED.sub("", resolved.read_text()), flags=re.M)}
            if anchor not in headings:
                dead.append(target)
    assert not dead, f"{page.relative_to(REPO)}: dead links {dead}"


def test_the_readme_stays_short():
    """About 150 lines with the claims block (test_claims keeps the block in step)."""
    assert len((REPO / "README.md").read_text().splitlines()) <= 150
