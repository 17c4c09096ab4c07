"""Regenerate results/: execute every notebook headlessly with papermill.

    python -m skelrepro.reproduce --profile smoke                      # synthetic data, seconds
    python -m skelrepro.reproduce --profile cpu --data ../shared/data  # real data, ~1 h
    python -m skelrepro.reproduce --profile cpu                        # the committed store alone
    python -m skelrepro.reproduce --profile paper --data ../shared/data

Each notebook receives the same parameters (profile, data_dir, out_dir, device, jobs; the
paths relative to the repository) and writes its tables and figures under ``out_dir``; the
executed copies go to ``out_dir/executed``, with ``run_times.csv``: how long each notebook
took, on which commit and machine. A failing notebook stops the run with a non-zero exit status.
"""
from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

import pandas as pd

from skelrepro.data.io import DataError
from skelrepro.experiments.context import context
from skelrepro.reporting import claims
from skelrepro.reporting.provenance import REPO, commit, dirty_sources, display_path, machine

NOTEBOOKS = REPO / "notebooks"


def in_order() -> list[Path]:
    """The notebooks in the order they run: by number, the summary last, as it reads the
    tables every other notebook writes."""
    return sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"), key=lambda p: (p.stem.endswith("_summary"), p.name))


def run(profile: str, data_dir: str | None | bool, out_dir: str | None,
        notebooks: list[str] | None = None, device: str = "cpu", jobs: int = 2) -> list[Path]:
    """Execute the notebooks (all, or those named) in order; returns the executed copies.

    ``data_dir`` / ``out_dir`` are as the user typed them (relative to the current folder);
    the notebooks receive them relative to the repository, so nothing records this
    machine's absolute layout. ``data_dir=False``: the results store alone, whatever the
    profile (experiments.context).
    """
    import papermill  # a test extra, not a dependency of the library

    data = display_path(Path(data_dir).expanduser().resolve()) if data_dir else data_dir
    out = display_path(Path(out_dir).expanduser().resolve()) if out_dir else None
    ctx = context(profile, data, out, device, jobs)  # validates before anything runs
    if ctx.out_dir.resolve() == (REPO / "results").resolve():
        dirty = dirty_sources()
        if dirty is None:
            raise DataError("results/ is published from committed sources only, and git cannot "
                            "tell whether this checkout's are")
        if dirty:
            raise DataError("results/ is published from committed sources only; commit or stash "
                            f"first: {', '.join(dirty[:5])}" + (" ..." if len(dirty) > 5 else ""))
    executed = ctx.out_dir / "executed"
    executed.mkdir(parents=True, exist_ok=True)
    times = read_times(executed / "run_times.csv")
    at = commit()  # what the notebooks run: taken before, as a commit may land meanwhile
    paths = in_order()
    if notebooks:
        paths = [p for p in paths if p.stem in notebooks or p.stem[:2] in notebooks]
        if not paths:
            raise DataError(f"no notebook matches {notebooks}")
    done = []
    for nb in paths:
        start = time.time()
        print(f"[{profile}] {nb.name} ...", flush=True)
        with contextlib.chdir(REPO):  # papermill records the paths it is given: relative ones
            papermill.execute_notebook(
                display_path(nb), display_path(executed / nb.name), kernel_name="python3",
                cwd=str(NOTEBOOKS), progress_bar=False,
                parameters={"profile": profile, "data_dir": data, "out_dir": display_path(ctx.out_dir),
                            "device": device, "jobs": jobs},
            )
        seconds = time.time() - start
        print(f"[{profile}] {nb.name} done in {seconds:.1f} s", flush=True)
        times = record_time(times, executed / "run_times.csv", nb.stem, seconds, profile, at)
        done.append(executed / nb.name)
    ledger = ctx.out_dir / "tables" / "claims.csv"
    if ctx.out_dir.resolve() == (REPO / "results").resolve() and ledger.is_file():
        readme = REPO / "README.md"  # its claims at a glance follow the ledger just written
        readme.write_text(claims.with_glance(readme.read_text(), pd.read_csv(ledger).fillna({"why": ""})))
    return done


TIME_COLUMNS = ["notebook", "seconds", "profile", "commit", "machine", "finished"]


def read_times(path: Path) -> pd.DataFrame:
    """The run times recorded so far (one row per notebook); checked before anything runs."""
    if not path.is_file():
        return pd.DataFrame(columns=TIME_COLUMNS)
    try:
        times = pd.read_csv(path, dtype=str)
    except (OSError, ValueError) as exc:
        raise DataError(f"{display_path(path)}: unreadable ({exc}); delete it to start afresh") from exc
    if list(times.columns) != TIME_COLUMNS:
        raise DataError(f"{display_path(path)}: columns {list(times.columns)}, expected {TIME_COLUMNS}; "
                        "delete it to start afresh")
    return times


def record_time(times: pd.DataFrame, path: Path, notebook: str, seconds: float, profile: str,
                at: str) -> pd.DataFrame:
    """Replace the notebook's row with this execution's (``at``: the commit it ran); a run of
    some notebooks keeps the rest."""
    row = pd.DataFrame([[notebook, f"{seconds:.1f}", profile, at, machine(),
                         time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())]], columns=TIME_COLUMNS)
    times = pd.concat([times[times["notebook"] != notebook], row]).sort_values("notebook")
    tmp = path.with_name(path.name + ".tmp")
    times.to_csv(tmp, index=False)
    tmp.replace(path)
    return times


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m skelrepro.reproduce", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profile", default="smoke", help="smoke | cpu | paper")
    parser.add_argument("--data", default=None, help="data folder (default: synthetic for smoke; for cpu and paper, the "
                        "committed results store alone, the cells that read raw windows skipped)")
    parser.add_argument("--no-data", action="store_true",
                        help="read the results store alone, whatever the profile (cells that read raw windows are skipped)")
    parser.add_argument("--out", default=None,
                        help="output folder (default: results/, or build/smoke for smoke)")
    parser.add_argument("--notebooks", nargs="*", help="only these notebooks (e.g. 01 02_skelnet)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--jobs", type=int, default=2, help="training processes (1 thread each)")
    args = parser.parse_args(argv)
    try:
        run(args.profile, False if args.no_data else args.data, args.out, args.notebooks, args.device, args.jobs)
    except (DataError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # papermill.PapermillExecutionError and friends
        print(f"error: a notebook failed: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
