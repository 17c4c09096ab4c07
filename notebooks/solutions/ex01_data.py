"""Notebook 01: the data, the test protocol and zero-velocity."""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.eval.evaluation import evaluate
from skelrepro.eval.metrics import euler_errors, expmap_to_euler
from skelrepro.experiments.evaldata import eval_data
from skelrepro.models.zero_velocity import zero_velocity


def eight_window_spread(ctx, dataset: str, action: str) -> pd.DataFrame:
    """Exercise 1.1: the 256 windows cut into 32 disjoint sets of 8; zero-velocity's MoF25
    on each, and its rank. The first set is srnn8 itself: the paper's number is one draw of 32."""
    data = eval_data(dataset, ctx.root, action)
    ev = evaluate(data, action, "win256", 25, zero_velocity)
    per_window = ev.errors.mean(axis=1)  # MoF25 of each window
    sets = per_window[: len(per_window) // 8 * 8].reshape(-1, 8).mean(axis=1)
    return pd.DataFrame({"set": np.arange(len(sets)), "MoF25": sets,
                         "rank": pd.Series(sets).rank(method="min").astype(int)})  # 1: the lowest error


def kept_dims_matter(ctx, dataset: str, action: str, frame: int = 9) -> dict[str, float]:
    """Exercise 1.2: the error of one frame, then again with the prediction's exp-map of a
    scored joint and of an unscored one turned by 0.5 rad: only the scored joint changes
    the error. A joint is scored where the ground truth's Euler angles move (std > 1e-4),
    the global translation and rotation never."""
    data = eval_data(dataset, ctx.root, action)
    ev = evaluate(data, action, "srnn8", 25, zero_velocity)
    target, pred, observed = ev.target[:1], ev.pred[:1], ev.observed[:1]
    spec = data.spec.euler
    base = euler_errors(pred, target, spec, observed)[0, frame]
    window = np.concatenate([observed, target], axis=1) if spec.std_over_window else target
    moving = expmap_to_euler(window[0], spec).std(axis=0) > 1e-4
    moving[:6] = False
    joints = range(2, target.shape[-1] // 3)
    scored = [j for j in joints if moving[3 * j:3 * j + 3].any()]
    unscored = [j for j in joints if not moving[3 * j:3 * j + 3].any()]
    out = {"error": float(base)}
    for name, joint in (("scored joint turned", scored[0]), ("unscored joint turned", unscored[0] if unscored else None)):
        if joint is None:
            out[name] = float("nan")
            continue
        turned = pred.copy()
        turned[..., 3 * joint] += 0.5
        out[name] = float(euler_errors(turned, target, spec, observed)[0, frame])
    return out
