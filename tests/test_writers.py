"""Each table and figure has exactly one notebook that writes it, and each notebook ends
with its claims."""
import json
import re
from collections import defaultdict
from pathlib import Path

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]_*.ipynb"))
WRITES = [re.compile(p) for p in (r"publish\(\s*\w+,\s*\"(\w+)\"", r"write_frame\(\s*\w+,\s*\"(\w+)\"",
                                  r"plots\.save\([^,]+,\s*ctx\.out_dir,\s*\"(\w+)\"",
                                  r"claims\.publish\(ctx,\s*\"(\d\d)\"")]


def _written(path: Path) -> set[str]:
    code = "\n".join("".join(c["source"]) for c in json.loads(path.read_text())["cells"]
                     if c["cell_type"] == "code")
    names = set()
    for i, pattern in enumerate(WRITES):
        names |= {f"claims_{m}" if i == 3 else m for m in pattern.findall(code)}
    return names


def test_no_two_notebooks_write_the_same_output():
    writers = defaultdict(list)
    for path in NOTEBOOKS:
        for name in _written(path):
            writers[name].append(path.stem)
    assert {"table1a", "table3_claims", "claims_05", "skelnet_training"} <= set(writers)  # the scan sees them
    shared = {name: nbs for name, nbs in writers.items() if len(nbs) > 1}
    assert not shared, shared


def test_every_notebook_ends_with_its_claims():
    """Its last cell publishes and shows its rows; notebook 06, which gathers them, opens
    with the ledger instead."""
    assert [p.stem[:2] for p in NOTEBOOKS] == [f"0{i}" for i in range(1, 10)]
    for path in NOTEBOOKS:
        code = ["".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"]
        if path.stem.endswith("_summary"):
            assert any("write_ledger" in c for c in code[:3]) and "claims_06" not in _written(path), path.name
        else:
            assert f"claims_{path.stem[:2]}" in _written(path), path.name
            assert "claims.publish(ctx" in code[-1] and "claims.closing(rows" in code[-1], path.name
