"""The reader's pages hold no number that no committed file holds, and no dead link.

Two checks. On a results page (the README, docs/findings/) a number with two or more
decimals is looked up among every value of the tables the page cites, rounded to 0-3
decimals: a three-decimal number is a sharp check, a two-decimal one a loose one (most
such values occur somewhere in a large table). On every page, every number, integers
included, must be in a committed file: the results (tables, plans, run times), the
measured benchmarks, the package's own source and data (its configuration, specs and
constants), a file the page names, or the exercises' names. What a number only names (a
table, a notebook, a year, a list item, a command in code) is left out first, each kind
with its reason below."""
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

# every number of a page: an integer (1,500 with its separator), a decimal, a sign
ANY_NUMBER = re.compile(r"(?<![\w.\-/#=,])[−-]?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?![\w]|\.\d|,\d{3})")
# what a number only names or quotes, removed before a page's numbers are read
NOT_A_VALUE = [
    (r"`[^`\n]*`", "code: a command, a path or a name"),
    (r"\]\([^)]*\)", "a link's target"),
    (r"^\s*\d+\.\s", "a numbered list's item"),
    (r"\b(?:Tables?|Figures?|[Nn]otebooks?|[Ll]ectures?|[Ii]ssues?|[Ss]ections?|Exercises?|Eq\.)\s+"
     r"(?:\d+(?:\.\d+)?[a-z]?(?:,\s*|\s+and\s+|\s*[–-]\s*|\s+or\s+)?)+", "what it names: a table, a figure, a notebook"),
    (r"\b\d\d_\w+", "a notebook's file name"),
    (r"\((?:19|20)\d\d\b|\b(?:AAAI|CVPR|ICCV|ECCV|NeurIPS|et al\.,?) (?:19|20)\d\d\b|\b20\d\d-\d\d-\d\d\b",
     "a citation's year, a date"),
    (r"Python \d+\.\d+", "a version"),
]
# numbers a page states that no file of ours holds, with where each comes from
ELSEWHERE = {
    "0.0005": "store.md: 2⁻¹¹ (float16's spacing near 1 rad), rounded; the page states 2⁻¹¹ beside it",
    "24000": "deviations.md: the iteration in the file name of the official CSS release's checkpoint",
}
HELD_EVERYWHERE = [
    *(REPO / "results" / "tables").glob("*.*"), *(REPO / "results" / "plans").glob("*.csv"),
    REPO / "results" / "executed" / "run_times.csv", *(REPO / "benchmarks" / "measured").glob("*"),
    *(REPO / "skelrepro").rglob("*.py"), *(REPO / "skelrepro").rglob("*.json"),
]
TEXT_FILES = (".csv", ".md", ".txt", ".json", ".py", ".tsv")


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


def _every_number(text: str) -> set[str]:
    """Every number a text holds, integers with separators and 1e-4 included, as written and
    rounded to 0-3 decimals."""
    raw = re.findall(r"\d+(?:\.\d+)?(?:e-?\d+)?", text)
    raw += [t.replace(",", "") for t in re.findall(r"\d{1,3}(?:,\d{3})+(?![\d,])", text)]
    out = set()
    for t in raw:
        x = float(t)
        out |= {f"{round(x, d):.{d}f}" for d in range(4)} | {f"{x:g}"}
    return out


@pytest.fixture(scope="module")
def held_everywhere() -> set[str]:
    held = set().union(*(_every_number(f.read_text()) for f in HELD_EVERYWHERE if f.suffix in TEXT_FILES))
    for nb in (REPO / "notebooks").glob("[0-9][0-9]_*.ipynb"):
        held |= set(re.findall(r"\*\*Exercise (\d+\.\d+)\.\*\*", nb.read_text()))
    return held


@pytest.mark.parametrize("page", ALL_PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_number_on_every_page_is_in_a_committed_file(page, held_everywhere):
    raw = page.read_text()
    named = [REPO / m for m in re.findall(r"`([\w./-]+\.\w+)`", raw)]
    held = held_everywhere.union(*(_every_number(f.read_text()) for f in named
                                   if f.suffix in TEXT_FILES and f.is_file()))
    text = FENCED.sub("", raw)
    for pattern, _why in NOT_A_VALUE:
        text = re.sub(pattern, " ", text, flags=re.M)
    missing = []
    for i, line in enumerate(text.splitlines(), 1):
        for token in ANY_NUMBER.findall(line):
            value = token.replace("−", "").lstrip("-").replace(",", "")
            key = value if "." in value else str(int(value))
            if key not in held and key not in ELSEWHERE:
                missing.append((i, token))
    assert not missing, f"{page.relative_to(REPO)}: numbers no committed file holds (line, number): {missing}"


def test_a_number_no_file_holds_is_caught(held_everywhere):
    """The check above can fail: a made-up core-hours figure is not held anywhere."""
    assert "21.41" not in held_everywhere and "21.14" in held_everywhere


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
