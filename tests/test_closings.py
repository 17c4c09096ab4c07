"""Every notebook ends with its own claims (notebook 06, which gathers them, opens with the ledger)."""
import json
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("0*.ipynb"))


def _code(path: Path) -> list[str]:
    return ["".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_each_notebook_ends_with_its_claims(path):
    number, code = path.stem[:2], _code(path)
    if number == "06":
        first = next(i for i, c in enumerate(code) if "write_ledger" in c)
        assert first <= 2, "notebook 06 opens with the ledger"
        assert not any("claims.publish(" in c for c in code)  # it gathers, it adds no rows
    else:
        assert f'claims.publish(ctx, "{number}", ' in code[-1] and "claims.closing(rows, " in code[-1]


def test_the_scan_sees_nine_notebooks():
    assert [p.stem[:2] for p in NOTEBOOKS] == [f"0{i}" for i in range(1, 10)]
