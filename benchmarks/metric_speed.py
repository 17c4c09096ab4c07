"""Speed of the Euler-angle metric: every evaluable action, 8 windows, 25 frames.

    python benchmarks/metric_speed.py --data ../shared/data
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from skelrepro import experiments as ex
from skelrepro.baselines import zero_velocity
from skelrepro.metrics import euler_errors
from skelrepro.protocol import SOURCE_LEN, test_windows, window_frames


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", required=True)
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    cases = []
    for dataset, actions in ex.available(args.data).items():
        for action in actions:
            data = ex.eval_data(dataset, args.data, action)
            raw = window_frames(data, test_windows(data, action, "srnn8", 25))
            pred = zero_velocity(raw[:, :SOURCE_LEN], 25)
            cases.append((data.spec.euler, pred, raw[:, SOURCE_LEN:], raw[:, :SOURCE_LEN]))
    times = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        for spec, pred, target, observed in cases:
            euler_errors(pred, target, spec, observed=observed)
        times.append(time.perf_counter() - start)
    print(f"{len(cases)} actions x 8 windows x 25 frames: median {np.median(times) * 1000:.1f} ms "
          f"for all of them ({np.median(times) * 1000 / len(cases):.2f} ms per action)")


if __name__ == "__main__":
    main()
