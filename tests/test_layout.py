"""The package's layers, read from its own imports: no import runs back up, and no
notebook's analysis imports another (what they share lives a layer down)."""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "skelrepro"
# bottom up (docs/architecture.md); the modules at the package's top sit above them all
LAYERS = ("data", "eval", "models", "training", "store", "reporting", "experiments", "analysis")


def _imports(path: Path) -> set[str]:
    """The skelrepro modules a file imports, by dotted name (its own package's included)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("skelrepro"):
            out |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("skelrepro")}
    return out


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def test_no_import_runs_back_up_a_layer():
    up = []
    for path in sorted(PACKAGE.rglob("*.py")):
        here = _layer("skelrepro." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts))
        if here is None:
            continue
        for module in _imports(path):
            there = _layer(module)
            if there is not None and LAYERS.index(there) > LAYERS.index(here):
                up.append(f"{path.relative_to(PACKAGE)} imports {module}")
    assert not up, up


def test_no_analysis_imports_another():
    modules = {p.stem for p in (PACKAGE / "analysis").glob("*.py") if p.stem != "__init__"}
    assert {"headline", "studies", "skeltnet", "summary", "cmu_gap", "baselines"} <= modules
    crossing = [f"{p.stem} imports {m}" for p in sorted((PACKAGE / "analysis").glob("*.py"))
                for m in _imports(p) if m.startswith("skelrepro.analysis.") and m.split(".")[2] != p.stem]
    assert not crossing, crossing
