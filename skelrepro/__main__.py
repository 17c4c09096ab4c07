"""Command line: ``python -m skelrepro {data check|data synth|train} ...``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from skelrepro.data.check import check_folder, format_report
from skelrepro.data.io import DataError
from skelrepro.data.manifest import data_id
from skelrepro.data.synthetic import write_synthetic
from skelrepro.experiments.context import context
from skelrepro.experiments.plan import JOBS, TABLES


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m skelrepro")
    sub = parser.add_subparsers(dest="command", required=True)
    data = sub.add_parser("data", help="inspect or generate data folders")
    dsub = data.add_subparsers(dest="data_command", required=True)
    check = dsub.add_parser("check", help="verify a data folder and report what is evaluable")
    check.add_argument("path")
    synth = dsub.add_parser("synth", help="write the synthetic dataset (both layouts)")
    synth.add_argument("path")
    synth.add_argument("--seed", type=int, default=0)
    train = sub.add_parser("train", help="train every run a profile's tables need")
    train.add_argument("--profile", default="cpu")
    train.add_argument("--tables", nargs="*", default=list(TABLES), choices=TABLES, metavar="TABLE",
                       help="the jobs to train (default: all): " + "; ".join(
                           f"{name} (notebook {spec.notebook})" for name, spec in JOBS.items()))
    train.add_argument("--data", required=True)
    train.add_argument("--jobs", type=int, default=2)
    train.add_argument("--device", default="cpu")
    args = parser.parse_args(argv)
    try:
        if args.command == "data" and args.data_command == "check":
            reports = check_folder(args.path)
            print(format_report(reports))
            print(f"data id: {data_id(args.path)}")
            return 1 if any(r.errors for r in reports) else 0
        if args.command == "data" and args.data_command == "synth":
            print(write_synthetic(args.path, seed=args.seed))
            return 0
        if args.command == "train":
            ctx = context(args.profile, str(Path(args.data).resolve()), device=args.device,
                          jobs=args.jobs)
            ctx.train(*args.tables, progress=True)
            return 0
    except (DataError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
