"""Does bf16 move the C-RNN's tables? The rule for using ``crnn_bf16`` in a profile: train
it beside the fp32 runs the profile already has (same actions, seed, budget) and compare
their MoF10 on the test windows, the paired difference with its 95% window-bootstrap
interval on 256 windows, against the 8-window noise.

    python benchmarks/crnn_bf16_check.py --data ../shared/data [--actions walking eating]

Trains (or finds in the cache) one ``crnn_bf16`` run per action at the profile's C-RNN
budget; the fp32 runs are notebook 04's (``train --tables skeltnet``).
"""
from __future__ import annotations

import argparse
import dataclasses

from skelrepro.context import context
from skelrepro.evaluation import evaluate
from skelrepro.experiments import run_eval_data, run_predictor
from skelrepro.plan import SHORT, skeltnet_runs
from skelrepro.studies import paired_difference
from skelrepro.train import train_runs


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", required=True)
    parser.add_argument("--profile", default="cpu")
    parser.add_argument("--actions", nargs="*", default=["walking", "eating"])
    args = parser.parse_args()
    ctx = context(args.profile, args.data, jobs=1)
    budget = ctx.profile.budget("crnn")
    plan = skeltnet_runs(ctx.avail, ctx.profile.seeds[0], ctx.profile)
    fp32 = {a: plan[("C-RNN", "h36m", a, SHORT)] for a in args.actions}
    bf16 = {a: dataclasses.replace(r, variant="crnn_bf16") for a, r in fp32.items()}
    train_runs(list(fp32.values()) + list(bf16.values()), ctx.root, ctx.data_id, budget,
               device=ctx.device, jobs=1)
    print(f"C-RNN MoF10 at {budget:,} iterations ({ctx.profile.name} profile), fp32 / bf16")
    for protocol in ctx.profile.protocols:
        evals = {}
        for name, runs in (("fp32", fp32), ("bf16", bf16)):
            evals[name] = {}
            for action, run in runs.items():
                predict = run_predictor(run, ctx.data_id, budget, ctx.device)
                data = run_eval_data(run, ctx.root, action)
                evals[name][("h36m", action)] = evaluate(data, action, protocol, SHORT, predict)
        for action in args.actions:
            a, b = (evals[n][("h36m", action)].summary()["MoF10"] for n in ("fp32", "bf16"))
            print(f"  {protocol:7s} {action:12s} {a:.3f} / {b:.3f}  (bf16 - fp32 {b - a:+.3f})")
        d = paired_difference(evals["fp32"], evals["bf16"])
        print(f"  {protocol:7s} mean bf16 - fp32 {d['difference']:+.3f}, 95% interval over the "
              f"windows [{d['ci_low']:+.3f}, {d['ci_high']:+.3f}]")


if __name__ == "__main__":
    main()
