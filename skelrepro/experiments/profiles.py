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
    ``snapshots`` and at ``iterations``: the curve a family's reduced budget is checked against."""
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
    # the convergence curves the reduced budgets are checked against, per family (plan.CURVE_RUNS:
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


# The CMU gap (notebook 07): the paper profile reads it at 30k, where whether the error
# still falls is one of its questions; the cpu profile at 10k, snapshots of the same runs.
GAP_SNAPSHOTS = (1_000, 2_000, 5_000, 10_000, 15_000, 20_000, 25_000)
CPU_GAP_ITERATIONS = 10_000
# The reduced budgets of the other families are compute budgets, each checked against one
# validation curve (the run's first training file held out, plan.CURVE_RUNS): notebook 04
# draws the C-RNN's (results/tables/crnn_curve.csv), notebook 08 RRNN's and CSS's
# (baseline_curves.csv), and each prints what its budget leaves (evaldata.budget_reading:
# the error at the budget, the lowest on the curve and what training on could still gain).
# Skel-TNet's SkelNets are the headline runs, read at the headline budget, so Table 5's
# SkelNet row is Table 1(b)'s.
CRNN_CURVE = Curve(get_family("crnn").official_iterations,
                   (250, 500, 1_000, 2_000, 3_000, 4_000, 5_000, 7_500, 10_000, 12_500))
CPU_CURVES = {"crnn": CRNN_CURVE,
              "rrnn": Curve(5_000, (250, 500, 1_000, 2_000, 3_000, 4_000)),
              "css": Curve(2_000, (250, 500, 1_000, 1_500))}
PAPER_CURVES = {"crnn": CRNN_CURVE,
                "rrnn": Curve(get_family("rrnn").official_iterations,
                              (1_000, 5_000, 10_000, 25_000, 50_000, 75_000)),
                "css": Curve(get_family("css").official_iterations,
                             (1_000, 2_000, 5_000, 10_000, 15_000))}
# The cpu profile trains the short-term Skel-TNet and RRNN models only, and of Table 4's
# baseline rows CSS's (one model per dataset serves every action; the paper puts CSS
# closest to SkelNet under noise); RRNN's 44 noisy runs come with the paper profile.
CPU_RRNN_ITERATIONS = CPU_CSS_ITERATIONS = 1_000
CPU_CRNN_ITERATIONS = 2_000

PAPER_ITERATIONS = get_family("skelnet").official_iterations
# The headline SkelNet tables (1a, 1b, 2) train every seed, so each cell has a seed spread
# beside its window bootstrap; the studies train the first (Profile.study_seeds).
HEADLINE_SEEDS = (0, 1, 2)

SMOKE_BUDGETS = {"skelnet": 60, "crnn": 10, "merging": 5, "rrnn": 3, "css": 2}

PROFILES = {
    "smoke": Profile("smoke", True, SMOKE_BUDGETS, HEADLINE_SEEDS, ("srnn8", "win256"),
                     study_iterations=20, study_snapshots=(10,), second_reading_iterations=10,
                     budget_check=(40,), gap_iterations=20, gap_snapshots=(10,),
                     curves={"crnn": Curve(SMOKE_BUDGETS["crnn"], (5,)), "rrnn": Curve(SMOKE_BUDGETS["rrnn"]),
                             "css": Curve(SMOKE_BUDGETS["css"])},
                     skeltnet_horizons=(10,), rrnn_horizons=(10,),
                     # CSS on 256 windows of every synthetic action: ~1.5 min of CI
                     baseline_protocols=("srnn8",), nearest_grid=((1, 5), (1, 10)),
                     # Table 4's CSS rows would be 6 more CSS runs (~1 min of CI); its
                     # noise path is the loop's, as SkelNet's, tested on its own (tests/test_engine.py)
                     noise_baselines=("RRNN",)),
    # studies: 2,000 iterations per run (1/15 of the paper's), set by compute (~200 runs);
    # the full and w/o-branches rows go on to 3k and 4k, so notebook 05 measures how far
    # the 2k table is from 4k and whether the gap between the two rows holds
    "cpu": Profile("cpu", False, {"skelnet": 15_000, "crnn": CPU_CRNN_ITERATIONS,
                                  "rrnn": CPU_RRNN_ITERATIONS, "css": CPU_CSS_ITERATIONS},
                   HEADLINE_SEEDS, ("srnn8", "win256"),
                   snapshots=(1_000, 2_000, 3_000, 4_000, 5_000, 10_000, 15_000),
                   study_iterations=2_000, study_snapshots=(1_000,),
                   second_reading_iterations=2_000, budget_check=(3_000, 4_000),
                   gap_iterations=CPU_GAP_ITERATIONS,
                   gap_snapshots=tuple(s for s in GAP_SNAPSHOTS if s < CPU_GAP_ITERATIONS),
                   curves=CPU_CURVES, skeltnet_horizons=(10,), rrnn_horizons=(10,),
                   noise_baselines=("CSS",)),
    "paper": Profile("paper", False, {}, HEADLINE_SEEDS, ("srnn8", "win256"),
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
