"""Two methods on the same test windows: how far apart, how sure the windows make us, and
how much the training seed moves it.

A *side* is one method's evaluations: ``{(dataset, action): [Evaluation, ...]}``, one per
training seed (a model-free method or a single-seed run has one). The gap is
``worse - better`` in mean Euler error over the horizon, averaged over the actions both
sides have: > 0 means the order the paper claims.
"""
from __future__ import annotations

import numpy as np

from skelrepro.eval.evaluation import Evaluation

Side = dict[tuple[str, str], list[Evaluation]]


def side(*per_seed: dict) -> Side:
    """A side from one ``{(dataset, action): Evaluation}`` per seed."""
    out: Side = {}
    for evals in per_seed:
        for key, ev in evals.items():
            out.setdefault(key, []).append(ev)
    return out


def _per_window(evs: list[Evaluation], frames) -> np.ndarray:
    """(seeds, W): each seed's error per window, averaged over ``frames`` (None: all; an
    int: the first ones; a sequence: those frame indices)."""
    idx = slice(None) if frames is None else slice(frames) if isinstance(frames, int) else list(frames)
    return np.stack([ev.errors[:, idx].mean(axis=1) for ev in evs])


def gap(better: Side, worse: Side, frames=None, n_boot: int = 2000,
        seed: int = 0) -> dict:
    """The gap (worse - better), its 95% window bootstrap and its spread over seeds.

    The bootstrap resamples each action's windows with replacement, the same windows for
    both sides (paired), from the seed-mean errors: it measures what the test windows
    alone can move. Seed ``i`` of one side is paired with seed ``i`` of the other, by
    position (a side with one seed serves every seed); ``seed_sd`` is the sample std of the
    per-seed gaps; ``windows`` the fewest windows of an action.
    """
    keys = sorted(set(better) & set(worse))
    empty = dict(difference=np.nan, ci_low=np.nan, ci_high=np.nan, seeds=0, seed_sd=np.nan,
                 seed_min=np.nan, seed_max=np.nan, actions=0, windows=0)
    if not keys:
        return empty
    rng = np.random.default_rng(seed)
    n_seeds = max(max(len(better[k]), len(worse[k])) for k in keys)
    per_seed, boots, windows = np.zeros(n_seeds), np.zeros(n_boot), 0
    for key in keys:
        starts = better[key][0].windows.starts
        if any(not np.array_equal(ev.windows.starts, starts) for ev in better[key] + worse[key]):
            raise ValueError(f"{key}: the two sides were scored on different windows")
        b, w = _per_window(better[key], frames), _per_window(worse[key], frames)
        if len(b) not in (1, n_seeds) or len(w) not in (1, n_seeds):
            raise ValueError(f"{key}: {len(b)} and {len(w)} seeds cannot be paired")
        per_seed += (np.broadcast_to(w, (n_seeds, w.shape[1])) - np.broadcast_to(b, (n_seeds, b.shape[1]))).mean(axis=1)
        d = w.mean(axis=0) - b.mean(axis=0)
        boots += d[rng.integers(0, len(d), (n_boot, len(d)))].mean(axis=1)
        windows = len(d) if not windows else min(windows, len(d))
    per_seed /= len(keys)
    boots /= len(keys)
    lo, hi = np.quantile(boots, [0.025, 0.975])
    return dict(difference=float(per_seed.mean()), ci_low=float(lo), ci_high=float(hi), seeds=n_seeds,
                seed_sd=float(per_seed.std(ddof=1)) if n_seeds > 1 else np.nan,
                seed_min=float(per_seed.min()), seed_max=float(per_seed.max()),
                actions=len(keys), windows=windows)


# "comparable": the paper's word where it puts two methods level; the band a gap must stay
# inside to be called that, in radians (twice the paper's printed precision of 0.01)
COMPARABLE = 0.02
KINDS = ("beats", "comparable", "no better")


def verdict(g: dict, ahead_of_zero_velocity: tuple[float, float] = (np.inf, np.inf),
            kind: str = "beats") -> tuple[str, str]:
    """(holds | contradicted | unresolved, why) for a 256-window ``gap`` of a claim of
    ``kind``: better "beats" worse (gap > 0), the two are "comparable" (|gap| < COMPARABLE),
    or worse is "no better" than better (gap > -COMPARABLE).

    The whole 95% window interval and every seed's gap must agree: holds when all lie on
    the claim's side, contradicted when all lie on the other, else unresolved. A side that
    is not ahead of zero-velocity at its budget has not learned enough for the comparison
    to mean anything: unresolved, whatever the gap; so is a margin that was not measured.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown kind of claim {kind!r}; known: {', '.join(KINDS)}")
    if not g or not g.get("actions"):
        return "unresolved", "not measured"
    if not all(np.isfinite([g["difference"], g["ci_low"], g["ci_high"]])):
        return "unresolved", "errors that are not finite"
    if any(np.isnan(a) for a in ahead_of_zero_velocity):
        return "unresolved", "the margin over zero-velocity was not measured"
    if min(ahead_of_zero_velocity) <= 0:
        return "unresolved", "a side is not ahead of zero-velocity"
    lows = [g["ci_low"]] + ([g["seed_min"]] if g["seeds"] > 1 else [])
    highs = [g["ci_high"]] + ([g["seed_max"]] if g["seeds"] > 1 else [])
    lo, hi = min(lows), max(highs)
    band = COMPARABLE
    if kind == "beats":
        holds, against = lo > 0, hi < 0
    elif kind == "comparable":
        holds, against = -band < lo and hi < band, lo >= band or hi <= -band
    else:  # no better
        holds, against = lo > -band, hi <= -band
    if holds:
        return "holds", ""
    if against:
        return "contradicted", ""
    if kind != "beats":
        return "unresolved", f"the interval or a seed crosses the ±{band} band"
    if g["ci_low"] > 0 or g["ci_high"] < 0:
        return "unresolved", "the seeds disagree"
    return "unresolved", "the window interval contains 0"
