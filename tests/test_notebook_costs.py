"""Each notebook's first cell says what it trains on the real data, as the committed plan costs it,
and whose runs it reads besides."""
import json
import re

import pandas as pd

from skelrepro.reporting.provenance import REPO
from skelrepro.reproduce import in_order

STATED = re.compile(r"first trains the (.+?) rows of `results/plans/cpu\.csv` "
                    r"\(([\d.]+) core-hours on an empty cache\)")
READS = re.compile(r"it also reads the (.+?) runs, which notebooks? (.+?) trains?;")


def _cells(path):
    return json.loads(path.read_text())["cells"]


def test_the_first_cell_names_the_jobs_the_notebook_trains_and_their_planned_cost():
    plan = pd.read_csv(REPO / "results" / "plans" / "cpu.csv").set_index("table")["core-hours"]
    trained_by: dict[str, str] = {}  # job -> the notebook (number) that trains it first
    for path in in_order():
        code = "\n".join("".join(c["source"]) for c in _cells(path) if c["cell_type"] == "code")
        calls = re.findall(r"ctx\.train\(([^)]*)\)", code)
        trains = {job for call in calls for job in re.findall(r"\"(\w+)\"", call)}
        first = "".join(_cells(path)[0]["source"])
        assert "`results/executed/run_times.csv`" in first, path.name
        new, reused = trains - set(trained_by), trains & set(trained_by)
        if not new:
            assert "it trains nothing" in first and not STATED.search(first), path.name
        else:
            m = STATED.search(first)
            assert m, f"{path.name}: its first cell does not say what it trains"
            assert set(re.findall(r"`(\w+)`", m.group(1))) == new, path.name
            assert float(m.group(2)) == round(plan[sorted(new)].sum(), 2), path.name
        m = READS.search(first)
        if reused:
            assert m, f"{path.name}: its first cell does not say which earlier runs it reads"
            assert set(re.findall(r"`(\w+)`", m.group(1))) == reused, path.name
            assert set(re.findall(r"\d\d", m.group(2))) == {trained_by[j] for j in reused}, path.name
        else:
            assert not m, path.name
        trained_by |= {job: path.stem[:2] for job in new}


def test_the_stated_smoke_times_are_the_committed_measurement():
    """The seconds in each first cell and in the course guide come from one recorded smoke
    regeneration (the runner's run_times.csv, committed under results/plans/)."""
    times = pd.read_csv(REPO / "results" / "plans" / "smoke_run_times.csv").set_index("notebook")
    assert set(times["profile"]) == {"smoke"} and set(times.index) == {p.stem for p in in_order()}
    assert times["commit"].nunique() == 1, "the smoke times come from more than one regeneration"
    guide = (REPO / "docs" / "teaching.md").read_text()
    for path in in_order():
        m = re.search(r"\*Running it:\* about (\d+) s on the synthetic data", "".join(_cells(path)[0]["source"]))
        assert m, f"{path.name}: its first cell states no smoke time"
        assert int(m.group(1)) == round(times.loc[path.stem, "seconds"]), path.name
    rows = re.findall(r"^\| \d\. [^|]+\| ([\d, ]+) \| (?:live|store) \| ([\d s,]+) \|", guide, flags=re.M)
    assert rows, "docs/teaching.md: no lecture table"
    for numbers, seconds in rows:
        for nb, s in zip(numbers.split(", "), seconds.split(", "), strict=True):
            stem = next(p.stem for p in in_order() if p.stem[:2] == nb)
            assert int(s.removesuffix(" s")) == round(times.loc[stem, "seconds"]), (nb, s)
