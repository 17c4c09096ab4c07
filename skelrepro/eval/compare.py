"""Two methods on the same test windows: how far apart, how sure the windows make us, and
how much the training seed moves it.

A *side* is one method's evaluations: ``{(dataset, action): [Evaluation, ...]}``, one per
training seed (a model-free method or a single-seed run has one). The gap is
``worse - better`` in mean Euler error over the horizon, averaged over the actions both
sides have: > 0 means the order the paper claims.
"""
from __future__ import annotations

from dataclasses import dataclass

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


@dataclass(frozen=True)
class Summed:
    """Two evaluations on the same windows, their errors added (see summed)."""
    errors: np.ndarray
    windows: object


def summed(a: Side, b: Side) -> Side:
    """Window by window, the errors of ``a`` plus those of ``b`` (seed by seed; a side of
    one seed serves every seed of the other), on the actions both have. A gap between two
    sums is a difference of differences with the same paired bootstrap: how a gap changes
    from one noise level to another, on the same windows."""
    out: Side = {}
    for key in sorted(set(a) & set(b)):
        n = max(len(a[key]), len(b[key]))
        if len(a[key]) not in (1, n) or len(b[key]) not in (1, n):
            raise ValueError(f"{key}: {len(a[key])} and {len(b[key])} seeds cannot be paired")
        pairs = [(a[key][min(i, len(a[key]) - 1)], b[key][min(i, len(b[key]) - 1)]) for i in range(n)]
        for x, y in pairs:
            if not np.array_equal(x.windows.starts, y.windows.starts):
                raise ValueError(f"{key}: the two sides were scored on different windows")
        out[key] = [Summed(x.errors + y.errors, x.windows) for x, y in pairs]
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


def level(s: Side, frames=None) -> float:
    """A side's error: each action's mean over windows (and seeds), averaged over actions."""
    return float(np.mean([_per_window(evs, frames).mean() for evs in s.values()])) if s else np.nan


# The paper prints errors to two decimals, so two errors it shows as level can differ by up
# to one unit of that digit: the band of "comparable" and "no better", the same in every row.
BAND = 0.01
KINDS = ("beats", "comparable", "no better", "breaks")
VERDICTS = ("holds", "contradicted", "unresolved", "under-trained", "not measured")


def verdict(g: dict, kind: str = "beats", *, margin: float = np.nan, paper_margin: float = np.nan,
            spread: tuple[float, str] | None = None) -> tuple[str, str]:
    """(verdict, why) of a claim about ``g``, the 256-window gap (worse - better, compare.gap).

    ``kind``: better "beats" worse (or worse "breaks": the same test), the two are
    "comparable", or worse is "no better" than better. ``margin``: how far the claim's subject
    (its better side) is ahead of zero-velocity on the same actions and windows;
    ``paper_margin``: the same with the paper's printed error in place of ours. ``spread``:
    the seed spread (sd of the gap over seeds) of this family, dataset and budget, and where
    it was measured, for a row with one seed.

    1. A claim counts only where its subject has learned: a margin under half the paper's
       (or not positive, where the paper prints none) is "under-trained", never a verdict.
       The other side may trail zero-velocity: often that is the claim.
    2. The interval is the 95% window bootstrap, widened to every seed's gap, or with one
       seed by the spread on each side of the gap.
    3. "beats" holds when the interval lies above 0 and is contradicted below it;
       "comparable" holds inside ±BAND, is contradicted when it lies wholly outside; "no
       better" holds above -BAND and is contradicted below it. Anything else is unresolved.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown kind of claim {kind!r}; known: {', '.join(KINDS)}")
    if not g or not g.get("actions"):
        return "not measured", "nothing here measures it"
    d = g["difference"]
    if not all(np.isfinite([d, g["ci_low"], g["ci_high"]])):
        return "unresolved", "errors that are not finite"
    if np.isnan(margin):
        return "unresolved", "the subject's margin over zero-velocity was not measured"
    if np.isfinite(paper_margin) and paper_margin > 0:
        if margin < paper_margin / 2:
            return "under-trained", (f"{margin:.3f} ahead of zero-velocity, under half the paper's "
                                     f"{paper_margin:.3f}")
    elif margin <= 0:
        return "under-trained", f"{margin:.3f} ahead of zero-velocity (the paper prints no margin)"
    lo, hi = g["ci_low"], g["ci_high"]
    if g["seeds"] > 1:
        lo, hi, within = min(lo, g["seed_min"]), max(hi, g["seed_max"]), "the seeds disagree"
    elif spread is not None and np.isfinite(spread[0]):
        lo, hi = min(lo, d - spread[0]), max(hi, d + spread[0])
        within = f"one seed, within the seed spread {spread[0]:.3f} ({spread[1]})"
    else:
        return "unresolved", "one seed, and no seed spread measured for it"
    if kind in ("beats", "breaks"):
        holds, against = lo > 0, hi < 0
        reason = "the window interval contains 0" if g["ci_low"] <= 0 <= g["ci_high"] else within
    elif kind == "comparable":
        holds, against = -BAND < lo and hi < BAND, lo >= BAND or hi <= -BAND
        reason = f"the interval crosses the ±{BAND} band"
    else:  # no better
        holds, against = lo > -BAND, hi <= -BAND
        reason = f"the interval crosses -{BAND}"
    if holds:
        return "holds", ""
    if against:
        return "contradicted", ""
    return "unresolved", reason


def readings_disagree(kind: str, decided: str, srnn8_difference: float) -> bool:
    """Whether the 8-window point reading points against a verdict the 256 windows reached."""
    d = srnn8_difference
    if decided not in ("holds", "contradicted") or not np.isfinite(d):
        return False
    if kind in ("beats", "breaks"):
        agrees = d > 0
    elif kind == "comparable":
        agrees = abs(d) < BAND
    else:
        agrees = d > -BAND
    return agrees != (decided == "holds")
