"""Tables 3 and 4 at the paper's budget, on one accelerator, end to end.

    python scripts/paper_studies.py --data DATA --out OUT --device cuda   # 30,000 iterations
    python scripts/paper_studies.py --data DATA --out OUT --iterations 4  # a CPU try-out

Trains every SkelNet run of Tables 3 and 4 (both noise readings) at ``--iterations``
(default: the paper profile's 30,000) into the run cache of the machine it runs on. On an
accelerator every run of a shape is one stacked model, its batches gathered on the
device. Then it scores them on 8 and 256 windows and writes the two tables, Table 3's
claims and their provenance (the device named) to ``OUT/tables``: only tables come back
from a lent machine, the checkpoints stay where they were trained.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import torch

from skelrepro.data.io import DataError
from skelrepro.analysis import studies
from skelrepro.experiments.context import context
from skelrepro.reporting.tables import write_frame


def device_name(device: str) -> str:
    if device.startswith("cuda") and torch.cuda.is_available():
        return torch.cuda.get_device_name(torch.device(device))
    return f"{device} (no accelerator)"


def run(data: str, out: str, device: str = "cuda", iterations: int | None = None,
        protocols: tuple[str, ...] | None = None) -> list[Path]:
    ctx = context("paper", data, out, device=device, jobs=1)
    n = iterations or ctx.profile.study_iterations
    snaps = tuple(s for s in ctx.profile.study_snapshots if s < n)
    ctx = dataclasses.replace(ctx, profile=dataclasses.replace(
        ctx.profile, study_iterations=n, second_reading_iterations=n, study_snapshots=snaps,
        protocols=protocols or ctx.profile.protocols))
    label = device_name(device)
    start = time.time()
    ctx.train("table3", "table4", "table4_variance", progress=True)
    trained = time.time() - start
    extra = {"device": label, "iterations": n, "training_seconds": round(trained, 1)}
    written = []
    ablations = {p: studies.ablation_evaluations(ctx, n, p) for p in ctx.profile.protocols}
    ctx.publish(studies.ablation_table(ctx, ablations, n), "table3",
                f"Table 3 at {n:,} iterations ({label})", **extra)
    write_frame(studies.claims_table(ablations), "table3_claims", ctx.out_dir,
                ctx.provenance("table3_claims", **extra))
    noisy = {p: studies.robustness_evaluations(ctx, p) for p in ctx.profile.protocols}
    ctx.publish(studies.robustness_table(ctx, noisy), "table4",
                f"Table 4 at {n:,} iterations ({label})", **extra)
    for name in ("table3", "table3_claims", "table4"):
        written += sorted((ctx.out_dir / "tables").glob(f"{name}.*"))
    print(f"trained in {trained / 60:.1f} min on {label}; evaluated in "
          f"{(time.time() - start - trained) / 60:.1f} min", flush=True)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="the data folder (real, or a synthetic one)")
    parser.add_argument("--out", required=True, help="where tables/ is written")
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--iterations", type=int, help="per run (default: the paper's)")
    parser.add_argument("--protocols", nargs="*", help="test protocols (default: srnn8 win256)")
    args = parser.parse_args(argv)
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        print("error: --device cuda but torch sees no CUDA device", file=sys.stderr)
        return 2
    try:
        protocols = tuple(args.protocols) if args.protocols else None
        for path in run(args.data, args.out, args.device, args.iterations, protocols):
            print(path)
    except (DataError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
