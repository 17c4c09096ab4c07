"""The course guide and the notebooks say the same thing: each notebook opens with the
sentence of what it teaches that docs/teaching.md gives it, and every notebook has one."""
from __future__ import annotations

import json
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
GOAL = "**What you will learn:** "


def test_each_notebook_opens_with_what_the_guide_says_it_teaches():
    guide = (REPO / "docs" / "teaching.md").read_text()
    goals = dict(re.findall(r"^- \*\*(\d\d)\*\*: (.+)$", guide, flags=re.M))
    notebooks = sorted((REPO / "notebooks").glob("[0-9][0-9]_*.ipynb"))
    assert sorted(goals) == [nb.name[:2] for nb in notebooks]
    for nb in notebooks:
        first = "".join(json.loads(nb.read_text())["cells"][0]["source"])
        line = next((l for l in first.splitlines() if l.startswith(GOAL)), None)
        assert line is not None, f"{nb.name}: its first cell has no '{GOAL.strip()}' line"
        assert line[len(GOAL):] == goals[nb.name[:2]], nb.name


def test_every_notebook_is_in_one_lecture():
    guide = (REPO / "docs" / "teaching.md").read_text()
    rows = re.findall(r"^\| \d\. [^|]+\| ([\d, ]+) \|", guide, flags=re.M)
    taught = [n.strip() for row in rows for n in row.split(",")]
    assert sorted(taught) == [nb.name[:2] for nb in sorted((REPO / "notebooks").glob("[0-9][0-9]_*.ipynb"))]
    assert len(rows) == 6  # lecture 5 of the first plan, four notebooks, is two
