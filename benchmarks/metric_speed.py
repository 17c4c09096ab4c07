"""Speed of the Euler-angle metric: every evaluable action, 8 windows, 25 frames; of
Rodrigues' formula, the library's entry-by-entry form against the matrix form it replaced
(I + sin K + (1 - cos) K @ K); and of the exp-map to Euler conversion, the five matrix
entries it reads against the whole matrix; each pair side by side on the same exp-maps.

    python benchmarks/metric_speed.py --data ../shared/data
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from skelrepro.eval.metrics import (FLOAT32_EPS, euler_errors, expmap_to_euler_angles, expmap_to_rotmat,
                                    rotmat_to_euler)
from skelrepro.eval.protocol import SOURCE_LEN, test_windows, window_frames
from skelrepro.experiments import evaldata as ex
from skelrepro.models.zero_velocity import zero_velocity


def matrix_form(r: np.ndarray) -> np.ndarray:
    theta = np.linalg.norm(r, axis=-1, keepdims=True)
    a = r / (theta + FLOAT32_EPS)
    zero = np.zeros_like(a[..., 0])
    k = np.stack([zero, -a[..., 2], a[..., 1], a[..., 2], zero, -a[..., 0], -a[..., 1], a[..., 0], zero],
                 axis=-1).reshape(r.shape[:-1] + (3, 3))
    theta = theta[..., None]
    return np.eye(3) + np.sin(theta) * k + (1.0 - np.cos(theta)) * (k @ k)


def rodrigues(repeat: int) -> None:
    r = np.random.default_rng(0).normal(size=(256, 75, 33, 3))
    samples = {"matrix form": [], "library": []}
    for _ in range(repeat):
        for name, fn in (("matrix form", matrix_form), ("library", expmap_to_rotmat)):
            start = time.perf_counter()
            fn(r)
            samples[name].append(time.perf_counter() - start)
    med = {k: np.median(v) * 1000 for k, v in samples.items()}
    diff = np.abs(matrix_form(r) - expmap_to_rotmat(r)).max()
    print(f"Rodrigues, 256 x 75 x 33 exp-maps: matrix form {med['matrix form']:.0f} ms, library "
          f"{med['library']:.0f} ms ({med['matrix form'] / med['library']:.2f}x); max |difference| {diff:.1e}")


def conversion(repeat: int) -> None:
    r = np.random.default_rng(0).normal(size=(256, 75, 33, 3))
    cases = {"whole matrix": lambda: rotmat_to_euler(expmap_to_rotmat(r)),
             "five entries": lambda: expmap_to_euler_angles(r)}
    samples = {name: [] for name in cases}
    for _ in range(repeat):
        for name, fn in cases.items():
            start = time.perf_counter()
            fn()
            samples[name].append(time.perf_counter() - start)
    med = {k: np.median(v) * 1000 for k, v in samples.items()}
    same = np.array_equal(cases["whole matrix"](), cases["five entries"]())
    print(f"exp-map to Euler, 256 x 75 x 33: whole matrix {med['whole matrix']:.0f} ms, five entries "
          f"{med['five entries']:.0f} ms ({med['whole matrix'] / med['five entries']:.2f}x); "
          f"bit-identical: {same}")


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
    rodrigues(max(3, args.repeat // 4))
    conversion(max(3, args.repeat // 4))


if __name__ == "__main__":
    main()
