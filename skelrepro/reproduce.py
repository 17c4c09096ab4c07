"""Regenerate results/: execute every notebook headlessly with papermill.

    python -m skelrepro.reproduce --profile smoke                      # synthetic data, seconds
    python -m skelrepro.reproduce --profile cpu --data ../shared/data  # real data, ~1 h
    python -m skelrepro.reproduce --profile paper --data ../shared/data

Each notebook receives the same parameters (profile, data_dir, out_dir, device, jobs) and
writes its tables and figures under ``out_dir``; the executed copies go to
``out_dir/executed``. A failing notebook stops the run with a non-zero exit status.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .data.io import DataError
from .data.synthetic import default_synthetic_root, write_synthetic
from .experiments import available
from .profiles import get_profile

REPO = Path(__file__).resolve().parent.parent
NOTEBOOKS = REPO / "notebooks"


def resolve_data(profile: str, data_dir: str | None) -> Path:
    """The data folder a profile runs on: the user's, or the generated synthetic one."""
    if data_dir:
        path = Path(data_dir).expanduser()
        if not path.is_dir():
            raise DataError(f"{path}: data folder not found")
        if not any(available(path).values()):
            raise DataError(f"{path}: no evaluable Human3.6M or CMU action found (expected "
                            f"{path}/h3.6m/dataset/S5/... or {path}/cmu_mocap/test/...)")
        return path.resolve()
    if get_profile(profile).synthetic:
        return write_synthetic(default_synthetic_root())
    raise DataError(f"profile {profile!r} runs on real data: pass --data PATH "
                    "(a folder holding h3.6m/dataset and/or cmu_mocap)")


def resolve_out(profile: str, out_dir: str | Path | None) -> Path:
    """Default output: results/ for real profiles, build/smoke for smoke (never results/)."""
    if out_dir:
        return Path(out_dir).expanduser().resolve()
    return REPO / ("build/smoke" if get_profile(profile).synthetic else "results")


def run(profile: str, data_dir: str | None, out_dir: Path, notebooks: list[str] | None = None,
        device: str = "cpu", jobs: int = 2) -> list[Path]:
    import papermill

    data = resolve_data(profile, data_dir)
    out_dir = resolve_out(profile, out_dir)
    executed = out_dir / "executed"
    executed.mkdir(parents=True, exist_ok=True)
    paths = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
    if notebooks:
        paths = [p for p in paths if p.stem in notebooks or p.stem[:2] in notebooks]
        if not paths:
            raise DataError(f"no notebook matches {notebooks}")
    done = []
    for nb in paths:
        start = time.time()
        print(f"[{profile}] {nb.name} ...", flush=True)
        papermill.execute_notebook(
            str(nb), str(executed / nb.name), kernel_name="python3", cwd=str(NOTEBOOKS),
            progress_bar=False,
            parameters={"profile": profile, "data_dir": str(data), "out_dir": str(out_dir),
                        "device": device, "jobs": jobs},
        )
        print(f"[{profile}] {nb.name} done in {time.time() - start:.1f} s", flush=True)
        done.append(executed / nb.name)
    return done


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m skelrepro.reproduce", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profile", default="smoke", help="smoke | cpu | paper")
    parser.add_argument("--data", default=None, help="data folder (default for smoke: synthetic)")
    parser.add_argument("--out", default=None,
                        help="output folder (default: results/, or build/smoke for smoke)")
    parser.add_argument("--notebooks", nargs="*", help="only these notebooks (e.g. 01 02_skelnet)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--jobs", type=int, default=2, help="training processes (1 thread each)")
    args = parser.parse_args(argv)
    try:
        run(args.profile, args.data, resolve_out(args.profile, args.out), args.notebooks,
            args.device, args.jobs)
    except (DataError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # papermill.PapermillExecutionError and friends
        print(f"error: a notebook failed: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
