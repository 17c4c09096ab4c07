"""Which training runs each table needs, and for how many iterations.

One place, used by the notebooks (each trains what its tables lack) and by
``python -m skelrepro train`` (which trains ahead for every table), so both always agree.
A :class:`Job` is a table's runs with the budget its rows report; runs shared by several
tables (the full SkelNet of Table 1a is also Table 3's "full" and Table 4's clean column)
are one run in the cache, read at each table's own budget.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

from skelrepro.experiments.profiles import Curve, Profile
from skelrepro.models.registry import FAMILIES, get_family
from skelrepro.training.runs import POOLED, RunConfig, Upstream

LONG, SHORT = 25, 10

# Table 3 of the paper, in its row order: label -> variant (models/skelnet.py VARIANTS)
TABLE3 = {
    "full": "skelnet",
    "w long prior": "long_prior",
    "w tanh": "tanh",
    "w/o residual connection": "no_residual",
    "w/o branches": "no_branches",
    "w/o branches, w/o LReLUs": "no_branches_no_lrelu",
    "w/o branches, w/o LReLUs, w/o dropout": "no_branches_no_lrelu_no_dropout",
    "SkelNet UD": "ud",
    "SkelNet LR": "lr",
}
# Our extra rows: where the official code and the paper's text disagree (docs/deviations.md)
TABLE3_EXTRA = {
    "paper widths 64-128-64 (ours)": "paper_widths",
    "no act./dropout after the shared layer (ours)": "no_final_act",
}

# The rows trained on past the study budget, to see whether it settles Table 3: the model
# and the ablation whose gap the paper's Figure 2 is about
BUDGET_CHECK = ("full", "w/o branches")

NOISE_LEVELS = (0.1, 0.3, 0.5)  # Table 4's values, in normalized space
# How a Table 4 value becomes the noise's standard deviation: the official code draws
# normal(0, value), i.e. value = std (headline); the paper's text calls it a variance.
NOISE_READINGS = {"std": lambda v: v, "variance": math.sqrt}


# Notebook 07: the training-side causes of the CMU gap, one change at a time to the pooled
# long-term run (label -> RunConfig fields). Every run holds the validation sequences out
# and is judged on them; its test score is a labelled diagnostic only.
CMU_GAP = {
    "headline regime": {},
    "speed augmentation (rows at rates 1, 2, 3)": {"train_rates": (1, 2, 3)},
    "no act./dropout after the shared layer": {"variant": "no_final_act"},
    "L2 weight 0.0001": {"changes": (("l2", 0.0001),)},
    "learning rate 0.005": {"changes": (("lr", 0.005),)},
    "learning rate 0.02": {"changes": (("lr", 0.02),)},
}
# ... and one model per action instead of the pooled one, with either statistics
CMU_GAP_PER_ACTION = {"per action": "per_action", "per action, pooled statistics": "pooled"}
CMU_GAP_REFERENCE = "headline regime"
# Second round, fixed in advance from an earlier training run's first-round validation
# verdicts at the cpu budget: these first-round changes all at once, in one pooled model and
# per action with the statistics of COMBINED_PER_ACTION_STATS (cmu_gap.second_round_text
# checks each against the current verdicts)
COMBINED_CHANGES = ("no act./dropout after the shared layer", "L2 weight 0.0001", "learning rate 0.02")
COMBINED_PER_ACTION_STATS = "per action, pooled statistics"


def _together(changes: tuple[str, ...]) -> dict:
    """One RunConfig change that makes every CMU_GAP change of ``changes`` at once."""
    fields = {k: v for c in changes for k, v in CMU_GAP[c].items() if k != "changes"}
    return {**fields, "changes": tuple(pair for c in changes for pair in CMU_GAP[c].get("changes", ()))}


CMU_GAP_COMBINED = _together(COMBINED_CHANGES)
COMBINED, COMBINED_PER_ACTION = ("second-round changes together",
                                 f"second-round changes together, {COMBINED_PER_ACTION_STATS}")


def curve_run(family: str) -> RunConfig:
    """The run whose validation curve checks a family's reduced budget (its model file's
    ``Family.curve``; Profile.curves), with the first training file of each action held out."""
    f = get_family(family)
    c = f.curve
    return RunConfig(c.dataset, c.action, c.t_out, family=family, variant=next(iter(f.variants)),
                     stats=c.stats, holdout=True)


CURVE_RUNS = {name: curve_run(name) for name, f in FAMILIES.items() if f.curve}  # the built-in ones

# Notebook 08: the trained baselines, as their papers ran them. RRNN "Residual (SA)": one
# model per action and horizon, in SkelNet's H3.6M regime. CSS: one model on every action
# of a dataset, pooled statistics, 25 frames (its short-term rows read the first 10).
BASELINES = {"RRNN": ("rrnn", "rrnn"), "CSS": ("css", "css")}

# Notebook 04 (Tables 5, 6 and the Skel-TNet rows of 1a, 1b, 2): the components of
# Skel-TNet and its ablations, label -> (family, variant, which upstream models it merges)
SKELTNET = {
    "SkelNet": ("skelnet", "skelnet", None),  # Table 5's row: the headline SkelNet (Table 1b)
    "spatial": ("skelnet", "long_prior", None),  # SkelNet with the long prior, S = 10
    "C-RNN": ("crnn", "crnn", None),  # the converging loss
    "C-RNN (sampling-based loss)": ("crnn", "crnn_sampling_loss", None),  # Table 5's "w/o"
    "Skel-TNet": ("merging", "merging", ("spatial", "C-RNN")),
    "w/o T": ("merging", "merging_without_t", ("spatial",)),  # Table 6
    "w/o S": ("merging", "merging_without_s", ("C-RNN",)),
    # ours, beside Table 6: the official code's flattening, which mixes the samples of a batch
    "official flattening": ("merging", "merging_official_flatten", ("spatial", "C-RNN")),
}

@dataclass(frozen=True)
class Job:
    table: str
    runs: tuple[RunConfig, ...]
    iterations: int  # the snapshot the table reports
    snapshots: tuple[int, ...] = ()  # extra snapshots kept on the way


@dataclass(frozen=True)
class Trained:
    """What ``Context.train`` trained: its jobs, which the notebooks read their budgets
    from, so that training and reading cannot disagree."""

    jobs: tuple[Job, ...]

    def budget(self, table: str, family: str | None = None) -> int:
        """The iterations ``table``'s rows report (of ``family``'s job, where a table trains
        several families)."""
        found = {j.iterations for j in self.jobs if j.table == table
                 and (family is None or all(r.family == family for r in j.runs))}
        if len(found) != 1:
            raise ValueError(f"{table}{f' ({family})' if family else ''}: "
                             f"{'no job' if not found else 'jobs of several budgets'} trained")
        return found.pop()


def reading_iterations(profile: Profile, reading: str) -> int:
    """The budget Table 4 reports for a noise reading."""
    return profile.study_iterations if reading == "std" else profile.second_reading_iterations


def noise_std(level: float, reading: str) -> float:
    try:
        return round(NOISE_READINGS[reading](level), 12)
    except KeyError:
        raise ValueError(f"unknown noise reading {reading!r}; known: {', '.join(NOISE_READINGS)}") from None


def headline_run(dataset: str, action: str, t_out: int, seed: int, **kw) -> RunConfig:
    """SkelNet's regime: H3.6M one model per action with its own statistics; CMU one model
    on every action with pooled statistics (pass ``action=POOLED``)."""
    stats = "pooled" if action == POOLED else "per_action"
    return RunConfig(dataset, action, t_out, stats=stats, seed=seed, **kw)


def study_runs(avail: dict[str, list[str]], seeds: tuple[int, ...], **kw) -> list[RunConfig]:
    """Long-term runs in the headline regime for every evaluable H3.6M action and pooled CMU."""
    runs = []
    for seed in seeds:
        runs += [headline_run("h36m", a, LONG, seed, **kw) for a in avail.get("h36m", [])]
        if avail.get("cmu"):
            runs.append(headline_run("cmu", POOLED, LONG, seed, **kw))
    return runs


def skelnet_runs(avail: dict[str, list[str]], seeds: tuple[int, ...],
                 cmu_per_action: tuple[str, ...] = ()) -> list[RunConfig]:
    """Every run of the SkelNet tables (1a, 1b, 2) and Figure 2 (notebook 02).

    The headline regime for every seed; the first seed also trains long-term per-action
    CMU models for ``cmu_per_action`` (a second, labelled row) and Figure 2's w/o branches.
    """
    runs: list[RunConfig] = []
    for seed in seeds:
        for t_out in (LONG, SHORT):
            runs += [headline_run("h36m", a, t_out, seed) for a in avail.get("h36m", [])]
            if avail.get("cmu"):
                runs.append(headline_run("cmu", POOLED, t_out, seed))
        if seed == seeds[0]:
            runs += [RunConfig("cmu", a, LONG, seed=seed) for a in cmu_per_action]
            if "eating" in avail.get("h36m", []):
                runs.append(RunConfig("h36m", "eating", LONG, variant="no_branches", seed=seed))
    return runs


def ablation_runs(avail: dict[str, list[str]], seeds: tuple[int, ...]) -> list[RunConfig]:
    """Table 3 (and Figure 2 on every action): every variant, long-term."""
    variants = list(TABLE3.values()) + list(TABLE3_EXTRA.values())
    return [r for v in variants for r in study_runs(avail, seeds, variant=v)]


def robustness_runs(avail: dict[str, list[str]], seeds: tuple[int, ...],
                    readings: tuple[str, ...] = tuple(NOISE_READINGS)) -> list[RunConfig]:
    """Table 4: SkelNet trained (and tested) with input noise; noise 0 is the clean run."""
    sigmas = dict.fromkeys([0.0] + [noise_std(v, r) for r in readings for v in NOISE_LEVELS])
    return [r for s in sigmas for r in study_runs(avail, seeds, noise_std=s)]


def cmu_gap_runs(avail: dict[str, list[str]], profile: Profile,
                 per_action: tuple[str, ...]) -> dict[str, list[RunConfig]]:
    """label -> the runs of each CMU_GAP / CMU_GAP_PER_ACTION configuration (long-term,
    validation held out): one pooled run, or one per action of ``per_action`` (the
    evaluable CMU actions with training files of their own)."""
    if not avail.get("cmu"):
        return {}
    (seed,) = profile.study_seeds
    out = {label: [headline_run("cmu", POOLED, LONG, seed, holdout=True, **kw)]
           for label, kw in CMU_GAP.items()}
    for label, stats in CMU_GAP_PER_ACTION.items():
        out[label] = [RunConfig("cmu", a, LONG, stats=stats, seed=seed, holdout=True)
                      for a in per_action]
    out[COMBINED] = [headline_run("cmu", POOLED, LONG, seed, holdout=True, **CMU_GAP_COMBINED)]
    out[COMBINED_PER_ACTION] = [RunConfig("cmu", a, LONG, stats=CMU_GAP_PER_ACTION[COMBINED_PER_ACTION_STATS],
                                          seed=seed, holdout=True, **CMU_GAP_COMBINED) for a in per_action]
    return out


def skeltnet_runs(avail: dict[str, list[str]], profile: Profile) -> dict[tuple, RunConfig]:
    """(label, dataset, action, t_out) -> run, for every SKELTNET component on every
    evaluable H3.6M action (one model each, as the official drivers train) and on pooled
    CMU (SkelNet's CMU regime), at each of the profile's Skel-TNet horizons. A merging run's
    upstream are the spatial and C-RNN runs of its window, at their budgets."""
    (seed,) = profile.study_seeds
    targets = [("h36m", a) for a in avail.get("h36m", [])]
    targets += [("cmu", POOLED)] if avail.get("cmu") else []
    out: dict[tuple, RunConfig] = {}
    for t_out in profile.skeltnet_horizons:
        for dataset, action in targets:
            base = headline_run(dataset, action, t_out, seed)
            for label, (family, variant, inputs) in SKELTNET.items():
                upstream = tuple(Upstream(out[(u, dataset, action, t_out)],
                                          profile.budget(SKELTNET[u][0])) for u in inputs or ())
                out[(label, dataset, action, t_out)] = dataclasses.replace(
                    base, family=family, variant=variant, upstream=upstream)
    return out


def baseline_runs(avail: dict[str, list[str]], profile: Profile) -> dict[tuple, RunConfig]:
    """(method, dataset, action, t_out) -> run for BASELINES on every evaluable action: RRNN
    on H3.6M at the profile's RRNN horizons, CSS's one 25-frame model per dataset read at
    both horizons (one run behind two keys)."""
    (seed,) = profile.study_seeds
    out: dict[tuple, RunConfig] = {}
    family, variant = BASELINES["RRNN"]
    for t_out in profile.rrnn_horizons:
        for action in avail.get("h36m", []):
            out[("RRNN", "h36m", action, t_out)] = headline_run(
                "h36m", action, t_out, seed, family=family, variant=variant)
    family, variant = BASELINES["CSS"]
    for dataset in ("h36m", "cmu"):
        if avail.get(dataset):
            run = headline_run(dataset, POOLED, LONG, seed, family=family, variant=variant)
            for action in avail[dataset]:
                for t_out in (SHORT, LONG):
                    out[("CSS", dataset, action, t_out)] = run
    return out


def baseline_noise_runs(avail: dict[str, list[str]], profile: Profile) -> dict[tuple, RunConfig]:
    """(method, dataset, action, level) -> run for the baselines' rows of Table 4: each of
    ``profile.noise_baselines`` long-term, trained and tested with input noise of std =
    the table's value (the official code's reading, SkelNet's headline rows), at every
    NOISE_LEVELS value and 0 (the clean run; CSS's is the run of its Table 1 rows). RRNN on
    every evaluable H3.6M action (the paper has no CMU RRNN), CSS's one model per dataset."""
    (seed,) = profile.study_seeds
    out: dict[tuple, RunConfig] = {}
    for level in (0.0,) + NOISE_LEVELS:
        sigma = noise_std(level, "std")
        if "RRNN" in profile.noise_baselines:
            family, variant = BASELINES["RRNN"]
            for action in avail.get("h36m", []):
                out[("RRNN", "h36m", action, level)] = headline_run(
                    "h36m", action, LONG, seed, family=family, variant=variant, noise_std=sigma)
        if "CSS" in profile.noise_baselines:
            family, variant = BASELINES["CSS"]
            for dataset in ("h36m", "cmu"):
                if avail.get(dataset):
                    run = headline_run(dataset, POOLED, LONG, seed, family=family, variant=variant,
                                       noise_std=sigma)
                    out.update({("CSS", dataset, a, level): run for a in avail[dataset]})
    return out


TABLE2_ACTIONS = ("eating", "smoking", "discussion")


def table_runs(table: str, avail: dict[str, list[str]], profile: Profile,
               cmu_per_action: tuple[str, ...] = ()) -> list[RunConfig]:
    """The runs one of notebook 02's outputs reads (all trained by the ``skelnet`` job)."""
    runs = skelnet_runs(avail, profile.seeds, cmu_per_action)
    pick = {
        "table1a": lambda r: r.variant == "skelnet" and r.t_out == LONG,
        "table1b": lambda r: r.variant == "skelnet" and r.t_out == SHORT,
        "table2": lambda r: (r.variant == "skelnet" and r.t_out == SHORT and r.dataset == "h36m"
                             and r.action in TABLE2_ACTIONS),
        "figure2": lambda r: r.dataset == "h36m" and r.action == "eating" and r.t_out == LONG,
        # the headline rows only (the CMU per-action models are a second, labelled row)
        "table1a_test_selection": lambda r: (r.variant == "skelnet" and r.t_out == LONG
                                             and (r.dataset == "h36m" or r.action == POOLED)),
    }
    if table not in pick:
        raise ValueError(f"unknown table {table!r}; known: {', '.join(pick)}")
    return [r for r in runs if pick[table](r)]


def headline_snapshots(profile: Profile) -> tuple[int, ...]:
    """The headline runs' snapshots: the profile's, plus every study budget (the "full" row
    of Table 3 and Table 4's clean column are these same runs, read there)."""
    studies = {profile.study_iterations, profile.second_reading_iterations, *profile.budget_check}
    return tuple(sorted(s for s in set(profile.snapshots) | studies if 0 < s < profile.iterations))


# ---------------------------------------------------------------- the jobs, as data
# Each entry: a job name -> the training it plans (its runs, the budget its rows report and
# the snapshots kept on the way), given the evaluable actions, the profile and the CMU
# actions with training files of their own. One entry per name, in the notebooks' order.

def _skelnet_job(avail, profile, cmu_per_action) -> list[Job]:
    return [Job("skelnet", tuple(skelnet_runs(avail, profile.seeds, cmu_per_action)),
                profile.iterations, headline_snapshots(profile))]


def _study(table: str, runs: list[RunConfig], profile: Profile) -> list[Job]:
    return [Job(table, tuple(runs), profile.study_iterations, profile.study_snapshots)]


def _table3_budget_job(avail, profile, cmu_per_action) -> list[Job]:
    """Table 3's BUDGET_CHECK rows trained on past the study budget (nothing to check
    where the study is the full budget)."""
    if not profile.budget_check:
        return []
    runs = [r for label in BUDGET_CHECK for r in study_runs(avail, profile.study_seeds, variant=TABLE3[label])]
    *snaps, last = sorted(set(profile.budget_check))
    keep = {*snaps, *profile.study_snapshots, profile.study_iterations}
    return [Job("table3_budget", tuple(runs), last, tuple(sorted(keep)))]


def _table4_variance_job(avail, profile, cmu_per_action) -> list[Job]:
    """Table 4 with the paper's word "variance" taken literally (std = sqrt(value))."""
    snaps = tuple(s for s in profile.study_snapshots if s < profile.second_reading_iterations)
    runs = robustness_runs(avail, profile.study_seeds, ("variance",))
    return [Job("table4_variance", tuple(runs), profile.second_reading_iterations, snaps)]


def _cmu_gap_job(avail, profile, cmu_per_action) -> list[Job]:
    runs = [r for rs in cmu_gap_runs(avail, profile, cmu_per_action).values() for r in rs]
    return [Job("cmu_gap", tuple(runs), profile.gap_iterations, profile.gap_snapshots)] if runs else []


def _curve_job(family: str):
    def plan(avail, profile, cmu_per_action) -> list[Job]:
        run = curve_run(family)
        if run.action == POOLED and avail.get(run.dataset) or run.action in avail.get(run.dataset, []):
            curve = profile.curves.get(family) or Curve(profile.budget(family))
            return [Job(f"{family}_curve", (run,), curve.iterations, curve.snapshots)]
        return []
    return plan


def _by_family(table: str, runs, profile: Profile, families: tuple[str, ...]) -> list[Job]:
    """One job per family (in ``families``' order: the Merging networks read the others),
    each at its family's budget; SkelNet's keep the headline snapshots below it."""
    runs = list(dict.fromkeys(runs))
    out = []
    for family in families:
        if mine := tuple(r for r in runs if r.family == family):
            budget = profile.budget(family)
            snaps = tuple(s for s in headline_snapshots(profile) if s < budget) if family == "skelnet" else ()
            out.append(Job(table, mine, budget, snaps))
    return out


@dataclass(frozen=True)
class JobSpec:
    notebook: str  # the notebook whose tables read the job's runs
    plan: Callable[[dict, Profile, tuple], list[Job]]  # (avail, profile, cmu_per_action) -> jobs


# Every job of the notebooks but the families' learning curves (job_specs adds those)
NOTEBOOK_JOBS = {
    "skelnet": JobSpec("02", _skelnet_job),
    "table3": JobSpec("05", lambda avail, profile, _: _study(
        "table3", ablation_runs(avail, profile.study_seeds), profile)),
    "table3_budget": JobSpec("05", _table3_budget_job),
    "table4": JobSpec("03", lambda avail, profile, _: _study(
        "table4", robustness_runs(avail, profile.study_seeds, ("std",)), profile)),
    "table4_variance": JobSpec("03", _table4_variance_job),
    "cmu_gap": JobSpec("07", _cmu_gap_job),
    "skeltnet": JobSpec("04", lambda avail, profile, _: _by_family(
        "skeltnet", skeltnet_runs(avail, profile).values(), profile, ("skelnet", "crnn", "merging"))),
    "baselines": JobSpec("08", lambda avail, profile, _: _by_family(
        "baselines", baseline_runs(avail, profile).values(), profile, ("rrnn", "css"))),
    "table4_baselines": JobSpec("09", lambda avail, profile, _: _by_family(
        "table4_baselines", baseline_noise_runs(avail, profile).values(), profile, ("rrnn", "css"))),
}


def job_specs() -> dict[str, JobSpec]:
    """Every job by name, in the order the notebooks use them: the notebooks' own, and each
    registered family's learning curve (``Family.curve``) before the first job of the
    notebook that reads it (a new family's, with no such job, last)."""
    curves = {f"{name}_curve": JobSpec(f.curve.notebook, _curve_job(name))
              for name, f in FAMILIES.items() if f.curve}
    out = {}
    for name, spec in NOTEBOOK_JOBS.items():
        for curve in [c for c, s in curves.items() if s.notebook == spec.notebook]:
            out[curve] = curves.pop(curve)
        out[name] = spec
    return {**out, **curves}


def tables() -> tuple[str, ...]:
    """Every job name, in the order the notebooks use them (with the families registered now)."""
    return tuple(job_specs())


JOBS = job_specs()  # the built-in families' (tables() sees a family registered later)
TABLES = tuple(JOBS)


def jobs(tables: tuple[str, ...], avail: dict[str, list[str]], profile: Profile,
         cmu_per_action: tuple[str, ...] = ()) -> list[Job]:
    """The training a set of tables needs under ``profile``, in the order given.

    ``table4`` is Table 4 with the noise value read as a standard deviation (the code's
    reading, the headline); ``table4_variance`` the same study with the paper's word
    "variance" taken literally; ``table3_budget`` trains the BUDGET_CHECK rows of Table 3 on
    past the study budget (the profile's ``budget_check``)."""
    if min(profile.study_iterations, profile.second_reading_iterations, profile.gap_iterations) <= 0:
        raise ValueError(f"profile {profile.name!r}: every study budget must be positive")
    specs = job_specs()
    unknown = [t for t in tables if t not in specs]
    if unknown:
        raise ValueError(f"unknown table {unknown[0]!r}; known: {', '.join(specs)}")
    return [job for table in tables for job in specs[table].plan(avail, profile, cmu_per_action)]
