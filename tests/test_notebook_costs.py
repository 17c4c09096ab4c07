"""Each notebook's first cell says what it trains on the real data, as the committed plan costs it."""
import json
import re

import pandas as pd

from skelrepro.reporting.provenance import REPO
from skelrepro.reproduce import in_order

STATED = re.compile(r"first trains the (.+?) rows of `results/plans/cpu\.csv` "
                    r"\(([\d.]+) core-hours on an empty cache\)")


def _cells(path):
    return json.loads(path.read_text())["cells"]


def test_the_first_cell_names_the_jobs_the_notebook_trains_and_their_planned_cost():
    plan = pd.read_csv(REPO / "results" / "plans" / "cpu.csv").set_index("table")["core-hours"]
    trained_before: set[str] = set()
    for path in in_order():
        code = "\n".join("".join(c["source"]) for c in _cells(path) if c["cell_type"] == "code")
        calls = re.findall(r"ctx\.train\(([^)]*)\)", code)
        trains = {job for call in calls for job in re.findall(r"\"(\w+)\"", call)}
        first = "".join(_cells(path)[0]["source"])
        assert "`results/executed/run_times.csv`" in first, path.name
        new = trains - trained_before
        if not new:
            assert "it trains nothing" in first and not STATED.search(first), path.name
        else:
            m = STATED.search(first)
            assert m, f"{path.name}: its first cell does not say what it trains"
            assert set(re.findall(r"`(\w+)`", m.group(1))) == new, path.name
            assert float(m.group(2)) == round(plan[sorted(new)].sum(), 2), path.name
        trained_before |= trains
