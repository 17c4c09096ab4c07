"""Is a results folder one consistent regeneration? The checks a reader would otherwise
make by hand: one commit, the families' code versions, data and profile behind every table, published
from committed sources; no machine's paths; executed notebooks that ran today's sources,
each timed on that commit.
"""
from __future__ import annotations

import csv
import json
import re
import tempfile
from pathlib import Path

from skelrepro.reporting.provenance import REPO

# what must agree across every provenance file of one regeneration
SHARED = ("commit", "code_versions", "data", "profile")
TEXT_SUFFIXES = {".csv", ".md", ".json", ".ipynb", ".txt", ".svg"}


def machine_paths(extra: tuple[str | Path, ...] = ()) -> list[str]:
    """The absolute folders no result may name: home, working, temporary, the checkout and
    the folder it sits in (where a data folder beside it lives)."""
    roots = {Path.home(), Path.cwd(), Path(tempfile.gettempdir()), REPO, REPO.parent, *map(Path, extra)}
    return sorted({str(p.resolve()) for p in roots if str(p.resolve()) != "/"}, key=len, reverse=True)


def provenance_problems(out_dir: Path) -> list[str]:
    problems, seen = [], {}
    for path in sorted((out_dir / "tables").glob("*.provenance.json")):
        try:
            prov = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            problems.append(f"{path.name}: unreadable ({exc})")
            continue
        if not isinstance(prov, dict):
            problems.append(f"{path.name}: not a JSON object")
            continue
        if prov.get("dirty", True) is not False or str(prov.get("commit", "")).endswith("+dirty"):
            problems.append(f"{path.name}: not known to be made from committed sources "
                            f"(dirty: {prov.get('dirty', 'not recorded')})")
        if missing := [k for k in SHARED if prov.get(k) is None]:
            problems.append(f"{path.name}: records no {', '.join(missing)}")
        for key in SHARED:
            seen.setdefault(key, {}).setdefault(str(prov.get(key)), []).append(path.name)
    for key, values in seen.items():
        if len(values) > 1:
            parts = "; ".join(f"{v} ({len(names)} files, e.g. {names[0]})" for v, names in values.items())
            problems.append(f"provenance disagrees on {key}: {parts}")
    return problems


def path_problems(out_dir: Path, forbidden: list[str]) -> list[str]:
    problems = []
    if not forbidden:
        return problems
    pattern = re.compile("|".join(re.escape(p) + r"(?=[/\\\"'\s,)]|$)" for p in forbidden))
    for path in sorted(out_dir.rglob("*")):
        if not path.is_file() or path.suffix not in TEXT_SUFFIXES:
            continue
        text = path.read_text(errors="replace")
        if m := pattern.search(text):
            problems.append(f"{path.relative_to(out_dir)}: names the absolute path {m.group(0)}")
    return problems


def code_cells(path: Path) -> list[str]:
    """A notebook's code cells, papermill's injected parameters left out."""
    nb = json.loads(path.read_text())
    return ["".join(c["source"]) if isinstance(c["source"], list) else c["source"]
            for c in nb["cells"] if c["cell_type"] == "code"
            and "injected-parameters" not in c.get("metadata", {}).get("tags", [])]


def timing_problems(out_dir: Path) -> list[str]:
    """The runner's run_times.csv: a time for every executed notebook, on the tables' commit."""
    names = sorted(p.stem for p in (out_dir / "executed").glob("*.ipynb"))
    times = out_dir / "executed" / "run_times.csv"
    if not names:
        return []
    if not times.is_file():
        return ["executed/run_times.csv: missing (the runner records each notebook's time there)"]
    try:
        with times.open(newline="") as f:
            reader = csv.DictReader(f)
            if not {"notebook", "commit"} <= set(reader.fieldnames or ()):
                return [f"executed/run_times.csv: no notebook and commit columns ({reader.fieldnames})"]
            rows = {r["notebook"]: r for r in reader}
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        return [f"executed/run_times.csv: unreadable ({exc})"]
    problems = []
    if missing := [n for n in names if n not in rows]:
        problems.append(f"executed/run_times.csv: no time for {', '.join(missing)}")
    commits = set()
    for path in (out_dir / "tables").glob("*.provenance.json"):
        try:
            commits.add(str(json.loads(path.read_text()).get("commit")))
        except (OSError, ValueError, AttributeError):
            continue  # provenance_problems reports it
    if other := sorted({r.get("commit") for r in rows.values()} - commits):
        problems.append("executed/run_times.csv: times from commits no table was made on: "
                        + ", ".join(map(str, other)))
    return problems


def notebook_problems(out_dir: Path, sources: Path) -> list[str]:
    problems = []
    for executed in sorted((out_dir / "executed").glob("*.ipynb")):
        source = sources / executed.name
        if not source.is_file():
            problems.append(f"executed/{executed.name}: no notebook of that name in {sources.name}/")
        elif code_cells(executed) != code_cells(source):
            problems.append(f"executed/{executed.name}: its code differs from {sources.name}/{executed.name}")
    return problems


def audit(out_dir: str | Path, sources: str | Path = REPO / "notebooks",
          forbidden: list[str] | None = None) -> list[str]:
    """Every inconsistency found in ``out_dir`` (empty: one clean regeneration). A folder
    with no table in it is a problem too: an empty check must not read as a clean one."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return [f"{out_dir}: no such folder"]
    if not any((out_dir / "tables").glob("*.provenance.json")):
        return [f"{out_dir}: no tables/*.provenance.json in it, so no regeneration to check"]
    forbidden = machine_paths() if forbidden is None else forbidden
    return (provenance_problems(out_dir) + path_problems(out_dir, forbidden)
            + timing_problems(out_dir) + notebook_problems(out_dir, Path(sources)))


def main(argv: list[str] | None = None) -> int:
    import argparse
    parser = argparse.ArgumentParser(prog="python -m skelrepro.reporting.audit", description=__doc__)
    parser.add_argument("folder", nargs="?", default=str(REPO / "results"),
                        help="a results folder (default: the checkout's results/)")
    found = audit(parser.parse_args(argv).folder)
    print("\n".join(found) or "consistent")
    return 1 if found else 0


if __name__ == "__main__":
    raise SystemExit(main())
