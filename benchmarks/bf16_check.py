"""Does bf16 move a GRU family's tables (the C-RNN, RRNN: gru_rollout.py)? The rule for
using ``<family>_bf16`` in a profile: train it beside the fp32 runs the profile already has
(same actions, seed, budget) and compare their MoF10 on the test windows, the paired
difference with its 95% window-bootstrap interval, against the 8-window noise.

    python benchmarks/bf16_check.py --data ../shared/data [--family crnn|rrnn] [--actions ...]

Trains (or finds in the cache) one bf16 run per action at the profile's budget for the
family; the fp32 runs are notebook 04's C-RNNs (``train --tables skeltnet``) or notebook
08's short-term RRNNs (``--tables baselines``).
"""
from __future__ import annotations

import argparse
import dataclasses

from skelrepro.eval.compare import gap, side
from skelrepro.experiments.context import context
from skelrepro.experiments.evaldata import evaluate_runs
from skelrepro.experiments.plan import SHORT, baseline_runs, skeltnet_runs
from skelrepro.training.loop import TrainRequest
from skelrepro.training.scheduler import train_runs


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", required=True)
    parser.add_argument("--profile", default="cpu")
    parser.add_argument("--family", choices=("crnn", "rrnn"), default="crnn")
    parser.add_argument("--actions", nargs="*", default=["walking", "eating"])
    args = parser.parse_args()
    ctx = context(args.profile, args.data, jobs=1)
    budget = ctx.profile.budget(args.family)
    if args.family == "crnn":
        label, plan = "C-RNN", skeltnet_runs(ctx.avail, ctx.profile)
    else:
        label, plan = "RRNN", baseline_runs(ctx.avail, ctx.profile)
    fp32 = {a: plan[(label, "h36m", a, SHORT)] for a in args.actions}
    bf16 = {a: dataclasses.replace(r, variant=f"{r.variant}_bf16") for a, r in fp32.items()}
    train_runs(list(fp32.values()) + list(bf16.values()),
               TrainRequest(ctx.root, ctx.data_id, budget, device=ctx.device), jobs=1)
    print(f"{label} MoF10 at {budget:,} iterations ({ctx.profile.name} profile), fp32 / bf16")
    for protocol in ctx.profile.protocols:
        evals = {}
        for name, runs in (("fp32", fp32), ("bf16", bf16)):
            scored = evaluate_runs(list(runs.values()), ctx.root, ctx.avail, budget, protocol,
                                   ctx.device)
            evals[name] = {("h36m", action): ev for (_, action), ev in scored.items()}
        for action in args.actions:
            a, b = (evals[n][("h36m", action)].summary()["MoF10"] for n in ("fp32", "bf16"))
            print(f"  {protocol:7s} {action:12s} {a:.3f} / {b:.3f}  (bf16 - fp32 {b - a:+.3f})")
        d = gap(side(evals["fp32"]), side(evals["bf16"]))
        print(f"  {protocol:7s} mean bf16 - fp32 {d['difference']:+.3f}, 95% interval over the "
              f"windows [{d['ci_low']:+.3f}, {d['ci_high']:+.3f}]")


if __name__ == "__main__":
    main()
