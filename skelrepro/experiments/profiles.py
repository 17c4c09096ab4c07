"""Profiles: how much work a regeneration does. They change budgets and data, never code.

- ``smoke``: the embedded synthetic data, a few iterations: seconds, for CI and a first look.
- ``cpu``: the real data, every evaluable action, half the paper's budget for the headline
  SkelNet tables (snapshots of the same runs the paper budget continues) and a smaller one
  for the ablation and robustness studies (Tables 3, 4), whose rows say so.
- ``paper``: the real data at the paper's budget (30,000 iterations) for every table.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from skelrepro.models.registry import get_family


@dataclass(frozen=True)
class Curve:
    """One run trained with its first training file held out and scored on it at
    ``snapshots`` and at ``iterations``: the curve a family's reduced budget is read off."""
    iterations: int
    snapshots: tuple[int, ...] = ()


@dataclass(frozen=True)
class Profile:
    name: str
    synthetic: bool  # use the generated dataset instead of a user's folder
    # family -> the iterations its runs are read at (a snapshot of the run); a family not
    # listed is read at its official budget. SkelNet's is the headline tables' budget.
    budgets: dict[str, int]
    seeds: tuple[int, ...]
    protocols: tuple[str, ...]  # test protocols reported
    snapshots: tuple[int, ...] = ()  # extra snapshots kept while training
    study_iterations: int = 0  # Tables 3 and 4 (ablations, noise), per run
    study_snapshots: tuple[int, ...] = ()
    second_reading_iterations: int = 0  # Table 4 with the noise value read as a variance
    # Table 3's "full" and "w/o branches" rows trained on past the study budget, with these
    # snapshots: a measured check of whether the budget settles the table (plan.BUDGET_CHECK)
    budget_check: tuple[int, ...] = ()
    # notebook 07 (the CMU gap): each configuration's budget, and the snapshots its
    # training-window and validation curves are read at
    gap_iterations: int = 0
    gap_snapshots: tuple[int, ...] = ()
    # the convergence curves the reduced budgets are chosen from, per family (plan.CURVE_RUNS:
    # the C-RNN of notebook 04, RRNN and CSS of notebook 08)
    curves: dict[str, Curve] = field(default_factory=dict)
    # notebook 04 (Skel-TNet): its horizons (its SkelNets, plain and spatial, are read at
    # the headline budget); notebook 08: RRNN's (CSS predicts 25 frames, its short-term
    # errors are the first 10 of them)
    skeltnet_horizons: tuple[int, ...] = (10, 25)
    rrnn_horizons: tuple[int, ...] = (10, 25)
    baseline_protocols: tuple[str, ...] = ()  # the protocols notebook 08 reports (): ``protocols``
    # the trained baselines whose Table 4 rows notebook 09 trains (plan.baseline_noise_runs),
    # each at its family's budget
    noise_baselines: tuple[str, ...] = ("RRNN", "CSS")
    # the nearest-neighbour baseline's validation grid, (ks, matches) (None: the full one,
    # nearest.GRID_K x GRID_MATCH); its choice is a search, so a budget
    nearest_grid: tuple[tuple[int, ...], tuple[int, ...]] | None = None

    @property
    def iterations(self) -> int:
        """The headline SkelNet budget (Tables 1a, 1b, 2)."""
        return self.budget("skelnet")

    def budget(self, family: str) -> int:
        """The iterations a run of ``family`` is read at under this profile."""
        return self.budgets.get(family, get_family(family).official_iterations)

    @property
    def study_seeds(self) -> tuple[int, ...]:
        """The seeds every table but the headline ones trains: the first."""
        return self.seeds[:1]


# The CMU gap (notebook 07, 22 runs on our copy: 7 pooled, 3 x 5 per action). The paper
# profile reads it at 30k, where whether the error still falls is one of its questions; the
# cpu profile at 10k (~1.2 h per 16 runs on 2 cores without AMX at ~45 ms per
# model-iteration), snapshots of the same runs that the paper profile continues.
GAP_SNAPSHOTS = (1_000, 2_000, 5_000, 10_000, 15_000, 20_000, 25_000)
CPU_GAP_ITERATIONS = 10_000
# Skel-TNet (notebook 04). One C-RNN iteration (both passes, batch 16, T = 10) costs
# ~0.25-0.37 s on one core of a machine without AMX (~0.13 s with AMX, where the bf16
# variant crnn_bf16 is ~1.6x faster still; the profiles do not use it: README), so the official
# 15,000 per action is ~1.3 h a run. The cpu profile trains the short-term models only, each
# C-RNN for 2,000 iterations, read off the convergence curve (notebook 04 shows all of it):
# the walking C-RNN's validation MoF10 is 1.248 / 1.154 / 1.154 / 1.090 / 1.089 / 1.089 /
# 1.060 / 1.051 / 1.040 / 1.035 / 1.025 at 250 / 500 / 1k / 2k / 3k / 4k / 5k / 7.5k / 10k /
# 12.5k / 15k (zero-velocity 1.354): flat from 2k to 4k, and the next 0.05 costs 2.5-5x the
# compute (the official 15k is 0.065 below 2k). ~24 C-RNNs x 2,000 x 0.3 s = 4 core-hours.
# Its 24 SkelNets (plain and spatial, 11 actions + CMU) are read at the headline 15,000, so
# Table 5's SkelNet row is Table 1(b)'s. An earlier cpu profile read them at 5,000, where the
# short-term SkelNet is barely ahead of zero-velocity (MoF10 0.809 against 0.819; 0.779 at
# 15k): that measured a weak component, not the merge. Going on from 5k to 15k cost ~1.8
# core-hours on the 2-core AMX machine (the spatial SkelNets, 1.6M parameters each, stack four
# at a time at ~0.15 s an iteration per stack; the eleven plain ones, 0.37M, stack together at
# ~0.12 s), and the 36 Merging networks that read them ~1 core-hour.
CRNN_CURVE = Curve(get_family("crnn").official_iterations, (250, 500, 1_000, 2_000, 3_000, 4_000, 5_000, 7_500,
                                      10_000, 12_500))
# The baselines (notebook 08). RRNN: ~0.8 s an iteration on one core (49 + T steps of a
# GRU-1024, bound by reading its weights), 100,000 officially: ~22 h a run. CSS: ~2.5-3.5 s
# (a discriminator and a generator update; 25 steps of the short-term encoder), 20,000
# officially: ~17 h. The cpu curves stop at 5,000 and 2,000 (about 1.1 h and 1.6 h; on a
# 2-core AMX machine 20 min and ~1 h). RRNN, short-term only, 1,000 iterations a run (11
# runs, ~2.5 core-hours), read off its curve: the walking RRNN's validation MoF10 is 1.757 /
# 1.562 / 1.334 / 1.325 / 1.285 / 1.289 / 1.299 at 250 / 500 / 1k / 2k / 3k / 4k / 5k
# (zero-velocity 1.354; training windows 0.915 ... 0.682): the fall ends at 1,000, and 5x
# the compute gains 0.035. CSS 1,000 (2 runs, ~1 core-hour on the AMX machine), read off its
# curve the same way: validation MoF25 over every H3.6M action 1.524 / 1.508 / 1.464 / 1.458 /
# 1.453 at 250 / 500 / 1k / 1.5k / 2k (zero-velocity 1.519; training windows 1.287 ... 1.169,
# zero-velocity 1.290): the fall ends at 1,000, and twice the compute gains 0.011.
CPU_CURVES = {"crnn": CRNN_CURVE,
              "rrnn": Curve(5_000, (250, 500, 1_000, 2_000, 3_000, 4_000)),
              "css": Curve(2_000, (250, 500, 1_000, 1_500))}
PAPER_CURVES = {"crnn": CRNN_CURVE,
                "rrnn": Curve(get_family("rrnn").official_iterations, (1_000, 5_000, 10_000, 25_000, 50_000, 75_000)),
                "css": Curve(get_family("css").official_iterations, (1_000, 2_000, 5_000, 10_000, 15_000))}
# Table 4's baseline rows (job table4_baselines) train each baseline again at every noise
# level at the same budgets, long-term: 44 RRNN runs (11 actions x 4 levels, the clean
# long-term one included) and 6 CSS runs (its clean ones are Table 1's). Measured on a 2-core
# AMX machine with other trainings sharing the cores: an RRNN iteration at T = 25 ~0.74 s, a
# CSS one ~3.5 s, so at 1,000 iterations ~9 + ~6 core-hours. The cpu profile trains CSS's rows
# only: one model per dataset serves every action of both datasets, and CSS is the baseline
# the paper puts closest to SkelNet under noise (1.26 against 1.24 at 0.1 on H3.6M; RRNN
# 1.65). RRNN's rows come with the paper profile.
CPU_RRNN_ITERATIONS = CPU_CSS_ITERATIONS = 1_000
CPU_CRNN_ITERATIONS = 2_000

PAPER_ITERATIONS = get_family("skelnet").official_iterations

PROFILES = {
    "smoke": Profile("smoke", True, {"skelnet": 60, "crnn": 10, "merging": 5, "rrnn": 3, "css": 2},
                     (0,), ("srnn8", "win256"),
                     study_iterations=20, study_snapshots=(10,), second_reading_iterations=10,
                     budget_check=(40,), gap_iterations=20, gap_snapshots=(10,),
                     curves={"crnn": Curve(10, (5,)), "rrnn": Curve(2), "css": Curve(2)},
                     skeltnet_horizons=(10,), rrnn_horizons=(10,),
                     # CSS on 256 windows of every synthetic action: ~1.5 min of CI
                     baseline_protocols=("srnn8",), nearest_grid=((1, 5), (1, 10)),
                     # Table 4's CSS rows would be 6 more CSS runs (~1 min of CI); its
                     # noise path is the generic loop's, tested on its own (tests/test_engine.py)
                     noise_baselines=("RRNN",)),
    # studies: 2,000 iterations per run (1/15 of the paper's), both readings of Table 4, a
    # budget set by compute: on a 2-core AVX-512 machine without AMX one SkelNet
    # model-iteration costs ~40-47 ms with two jobs, so each 1k of the ~200 study runs takes
    # 65-95 min. The full and w/o-branches rows go on to 3k and 4k: notebook 05 measures how
    # far the 2k table is from 4k and whether the gap between the two rows holds (on H3.6M
    # it does; on CMU it shrinks). The full model is far from converged at 4k:
    # the previous trainer's snapshots put the H3.6M long-term average at 1.197 / 1.181 /
    # 1.187 after 5k / 10k / 15k (srnn8).
    "cpu": Profile("cpu", False, {"skelnet": 15_000, "crnn": CPU_CRNN_ITERATIONS,
                                  "rrnn": CPU_RRNN_ITERATIONS, "css": CPU_CSS_ITERATIONS},
                   (0,), ("srnn8", "win256"),
                   snapshots=(1_000, 2_000, 3_000, 4_000, 5_000, 10_000, 15_000),
                   study_iterations=2_000, study_snapshots=(1_000,),
                   second_reading_iterations=2_000, budget_check=(3_000, 4_000),
                   gap_iterations=CPU_GAP_ITERATIONS,
                   gap_snapshots=tuple(s for s in GAP_SNAPSHOTS if s < CPU_GAP_ITERATIONS),
                   curves=CPU_CURVES, skeltnet_horizons=(10,), rrnn_horizons=(10,),
                   noise_baselines=("CSS",)),
    "paper": Profile("paper", False, {}, (0,), ("srnn8", "win256"),
                     snapshots=(5_000, 10_000, 15_000, 20_000, 25_000),
                     study_iterations=PAPER_ITERATIONS,
                     study_snapshots=(5_000, 10_000, 15_000, 20_000, 25_000),
                     second_reading_iterations=PAPER_ITERATIONS,
                     gap_iterations=PAPER_ITERATIONS, gap_snapshots=GAP_SNAPSHOTS,
                     curves=PAPER_CURVES),
}


def get_profile(name: str) -> Profile:
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown profile {name!r}; known: {', '.join(PROFILES)}") from None
