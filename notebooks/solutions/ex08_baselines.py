"""Notebook 08: the baselines, and choosing on validation."""
from __future__ import annotations

import numpy as np
import pandas as pd

from skelrepro.eval.evaluation import evaluate
from skelrepro.experiments.evaldata import eval_data, nearest_grid
from skelrepro.experiments.records import first_frames
from skelrepro.models.nearest import Choice, choose, nearest_neighbour


def choose_on_test(ctx, dataset: str, t_out: int = 25, grid=((1, 5), (1, 10))) -> dict:
    """Exercise 8.1: the nearest neighbour's (k, match) chosen on validation, and the one a
    look at the test windows would pick; each choice's average test MoF. Picking on test
    can only look better: that is why it is never a result."""
    actions = ctx.avail[dataset]
    scores = nearest_grid(ctx, dataset, actions, t_out, grid)
    on_validation = choose(scores)
    metric = f"MoF{t_out}"
    test = {}
    for k in grid[0]:
        for match in grid[1]:
            choice = Choice(k, match)
            test[choice] = np.mean([evaluate(eval_data(dataset, ctx.root, a), a, "srnn8", t_out,
                                             nearest_neighbour(eval_data(dataset, ctx.root, a), a, choice)
                                             ).summary()[metric] for a in actions])
    on_test = min(test, key=test.get)
    return {"validation choice": on_validation.label(), "its test MoF": test[on_validation],
            "test choice": on_test.label(), "its test MoF (optimistic)": test[on_test]}


def short_from_long(observed: np.ndarray) -> float:
    """Exercise 8.2: CSS's short-term rows are the first 10 frames of its 25-frame rollout.
    With an autoregressive stand-in, check that reading them that way changes nothing."""
    def rollout(obs, t):  # constant velocity, each predicted frame fed back as the next input
        frames = [obs[:, -2], obs[:, -1]]
        for _ in range(t):
            frames.append(2 * frames[-1] - frames[-2])
        return np.stack(frames[2:], axis=1)
    f = first_frames(rollout, 25)
    return float(np.abs(f(observed, 10) - rollout(observed, 10)).max())


def grid_table(ctx, dataset: str) -> pd.DataFrame:
    """The validation grid the choice is read from (the notebook's nearest_grid table)."""
    return nearest_grid(ctx, dataset, ctx.avail[dataset], 25, ((1, 5), (1, 10)))
