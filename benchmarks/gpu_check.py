"""Does an accelerator train what the CPU trains? Short runs of every family on both.

    python benchmarks/gpu_check.py                      # --device cuda, the synthetic data
    python benchmarks/gpu_check.py --data ../shared/data --iterations 20
    python benchmarks/gpu_check.py --device cpu         # the same path on the CPU (a test)

The smoke profile's Skel-TNet runs (SkelNet, spatial SkelNet, two C-RNNs, four Merging
networks) and baselines (RRNN, CSS) of two H3.6M actions train for ``--iterations`` on the
CPU and on ``--device``, each in a cache of its own; then every run's srnn8 MoF is compared.
Not bitwise: cuBLAS and the CPU's kernels add in different orders, so float32 results
differ in their last bits from the first step on and training carries that along; over a
few dozen iterations it stays far below the 0.01 rad the tables resolve. The check passes
when every |difference| <= ``--tolerance`` (default 1e-3 rad).

It also prints ms per model-iteration on both devices and, with ``--data``, the paper
profile's training on the device: ``train --plan``'s estimate with each family's time
scaled by the ratio measured here (stacking on the device is not counted in; a bound).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import torch

from skelrepro.data.manifest import data_id
from skelrepro.data.synthetic import write_synthetic
from skelrepro.eval.evaluation import evaluate
from skelrepro.experiments.context import context
from skelrepro.experiments.cost import cost_table, load_speeds, scaled
from skelrepro.experiments.evaldata import available, run_actions, run_eval_data
from skelrepro.experiments.plan import TABLES, baseline_runs, skeltnet_runs
from skelrepro.experiments.profiles import get_profile
from skelrepro.training.loop import TrainRequest
from skelrepro.training.scheduler import set_threads, train_runs
from skelrepro.training.snapshots import load_snapshot, predictor

ORDER = ("skelnet", "crnn", "rrnn", "css", "merging")  # the Merging networks read the others


def check_runs(root: Path, iterations: int):
    """The runs to compare, and the smoke profile with every family at ``iterations``."""
    base = get_profile("smoke")
    profile = dataclasses.replace(base, budgets={f: iterations for f in ORDER})
    avail = {"h36m": available(root)["h36m"][:2]}
    runs = list(dict.fromkeys([*skeltnet_runs(avail, profile).values(),
                               *baseline_runs(avail, profile).values()]))
    return runs, avail


def train_and_score(runs, avail, root: Path, iterations: int, device: str, cache: Path):
    did, seconds, scores = data_id(root), {}, {}
    for family in ORDER:
        mine = [r for r in runs if r.family == family]
        start = time.perf_counter()
        train_runs(mine, TrainRequest(root, did, iterations, cache=cache, device=device, progress=False))
        seconds[family] = (time.perf_counter() - start) / (iterations * len(mine)) * 1000
    for run in runs:
        predict = predictor(load_snapshot(run, did, iterations, device, cache), device)
        for action in run_actions(run, avail):
            ev = evaluate(run_eval_data(run, root, action), action, "srnn8", run.t_out, predict)
            scores[(run, action)] = ev.summary()[f"MoF{run.t_out}"]
    return seconds, scores


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--data", help="a data folder (default: the synthetic data, generated)")
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--tolerance", type=float, default=1e-3, help="radians, on MoF")
    args = parser.parse_args(argv)
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        print("error: --device cuda but torch sees no CUDA device", file=sys.stderr)
        return 2
    set_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(args.data) if args.data else write_synthetic(Path(tmp) / "data", seed=0)
        runs, avail = check_runs(root, args.iterations)
        ms_cpu, cpu = train_and_score(runs, avail, root, args.iterations, "cpu", Path(tmp) / "cpu")
        ms_dev, dev = train_and_score(runs, avail, root, args.iterations, args.device, Path(tmp) / "dev")
    rows = [dict(family=r.family, run=r.label(), action=a, cpu=cpu[(r, a)], device=dev[(r, a)],
                 difference=dev[(r, a)] - cpu[(r, a)]) for (r, a) in cpu]
    table = pd.DataFrame(rows)
    name = torch.cuda.get_device_name(torch.device(args.device)) if args.device.startswith("cuda") else args.device
    print(f"srnn8 MoF after {args.iterations} iterations, CPU against {name}:")
    print(table.round(6).to_string(index=False))
    worst = float(table["difference"].abs().max())
    print(f"largest |difference| {worst:.2e} rad (tolerance {args.tolerance:g})")
    speed = pd.DataFrame([dict(family=f, cpu_ms=ms_cpu[f], device_ms=ms_dev[f],
                               speed_up=ms_cpu[f] / ms_dev[f]) for f in ORDER])
    print("ms per model-iteration (wall time of train_runs, start-up included):")
    print(speed.round(2).to_string(index=False))
    if args.data:
        ctx = context("paper", args.data)
        estimate = cost_table(ctx.jobs_for(*TABLES), ctx.data_id, scaled(
            load_speeds(), {f: ms_dev[f] / ms_cpu[f] for f in ORDER}, name))
        total = estimate.iloc[-1]
        print(f"paper profile on {name}: {total['to train']:,} iterations still to train, about "
              f"{total['core-hours']:.1f} device-hours (train --plan's speeds scaled by the ratios above)")
    return 0 if worst <= args.tolerance else 1


if __name__ == "__main__":
    sys.exit(main())
