"""Command line: ``python -m skelrepro {data check|data synth|store check|train [--plan|--hours H]} ...``."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from skelrepro.data.check import check_folder, format_report
from skelrepro.data.io import DataError
from skelrepro.data.manifest import data_id
from skelrepro.data.synthetic import write_synthetic
from skelrepro.experiments.context import context
from skelrepro.experiments.cost import cost_table, load_speeds
from skelrepro.experiments.fill import fill
from skelrepro.experiments.plan import job_specs
from skelrepro.experiments.records import store_for
from skelrepro.experiments.reference import REWRITE
from skelrepro.reporting.provenance import display_path
from skelrepro.store.record import StoreError, read_record
from skelrepro.training.executors import executor


def print_plan(ctx, tables: list[str], fmt: str) -> None:
    speeds = load_speeds()
    store = store_for(ctx)
    keys = set(store.keys())
    held = {r for job in ctx.jobs_for(*tables) for r in job.runs if r.key(ctx.data_id) in keys}
    table = cost_table(ctx.jobs_for(*tables), ctx.data_id, speeds, held=held)
    if fmt == "csv":
        print(table.to_csv(index=False), end="")
    elif fmt == "json":
        print(json.dumps({"profile": ctx.profile.name, "data_id": ctx.data_id,
                          "speeds": {"machine": speeds.machine, "measured": speeds.measured},
                          "tables": table.to_dict(orient="records")}, indent=2))
    else:
        print(f"{ctx.profile.name} profile on {ctx.data_label} ({ctx.data_id}); records in "
              f"{display_path(store.folder)}; core-hours to make the missing ones at the speeds "
              f"measured on {speeds.label()} (one thread per run):")
        print(table.to_string(index=False))


def check_store(root: Path) -> int:
    """Every record under ``root`` (one folder per profile), and every reference file beside
    them (experiments/reference.py), read back and checked."""
    paths = sorted(root.glob("*/*.npz"))
    references = sorted(root.glob("*/reference/*/*.npz"))
    bad = []
    for path in paths:
        try:
            read_record(path, path.stem)
        except StoreError as exc:
            bad.append(str(exc))
    for path in references:
        try:
            read_record(path, f"reference/{path.parent.name}/{path.stem}", fix=REWRITE)
        except StoreError as exc:
            bad.append(str(exc))
    for line in bad:
        print(line)
    for profile in sorted({p.parent.name for p in paths} | {p.parents[2].name for p in references}):
        sizes = [p.stat().st_size for p in paths if p.parent.name == profile]
        refs = [p.stat().st_size for p in references if p.parents[2].name == profile]
        print(f"{profile}: {len(sizes)} records, {sum(sizes) / 1024 ** 2:.2f} MB "
              f"({sum(sizes) / max(len(sizes), 1) / 1024:.0f} KB on average); {len(refs)} reference "
              f"files, {sum(refs) / 1024 ** 2:.2f} MB")
    total = len(paths) + len(references)
    print(f"{total - len(bad)} of {total} files whole")
    return 1 if bad else 0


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
    store = sub.add_parser("store", help="inspect the results store")
    ssub = store.add_subparsers(dest="store_command", required=True)
    scheck = ssub.add_parser("check", help="read every record back whole; list its size per profile")
    scheck.add_argument("path", nargs="?", default="results/store")
    train = sub.add_parser("train", help="train every run a profile's tables need")
    train.add_argument("--profile", default="cpu")
    specs = job_specs()  # with any family registered by now
    train.add_argument("--tables", nargs="*", default=list(specs), choices=tuple(specs), metavar="TABLE",
                       help="the jobs to train (default: all): " + "; ".join(
                           f"{name} (notebook {spec.notebook})" for name, spec in specs.items()))
    train.add_argument("--data", required=True)
    train.add_argument("--jobs", type=int, default=2, help="local processes (one thread each)")
    train.add_argument("--device", default="cpu")
    train.add_argument("--out", help="the results folder whose store/ holds the records "
                                     "(default: results/ for real data, build/smoke for synthetic)")
    train.add_argument("--plan", action="store_true",
                       help="train nothing: print per table the runs, the iterations still to "
                            "train and the estimated core-hours")
    train.add_argument("--hours", type=float,
                       help="fill the results store: train and evaluate the missing records "
                            "in priority order, stopping before this many hours")
    train.add_argument("--format", choices=("text", "csv", "json"), default="text",
                       help="with --plan: how to print it")
    train.add_argument("--executor", choices=("local", "dask"), default="local",
                       help="where the tasks run: this machine's processes, or a Dask cluster")
    train.add_argument("--scheduler", help="with --executor dask: the scheduler's address")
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
        if args.command == "store" and args.store_command == "check":
            return check_store(Path(args.path))
        if args.command == "train":
            ctx = context(args.profile, str(Path(args.data).resolve()), out_dir=args.out,
                          device=args.device, jobs=args.jobs)
            if args.plan:
                print_plan(ctx, args.tables, args.format)
                return 0
            if args.hours is not None:
                if args.hours <= 0:
                    raise ValueError(f"--hours {args.hours:g}: give a positive number of hours")
                fill(ctx, args.hours, tuple(args.tables), progress=True,
                     executor=executor(args.executor, args.jobs, args.scheduler))
                return 0
            ctx.train(*args.tables, progress=True,
                      executor=executor(args.executor, args.jobs, args.scheduler))
            return 0
    except (DataError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
