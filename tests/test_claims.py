"""Paired comparisons and the claims ledger: verdicts that could go either way."""
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest

from skelrepro.data.io import DataError
from skelrepro.eval.compare import gap, side, verdict
from skelrepro.reporting import claims


@dataclass
class _Windows:
    starts: np.ndarray


@dataclass
class _Ev:
    errors: np.ndarray
    windows: _Windows


def _ev(errors):
    errors = np.asarray(errors, float)
    return _Ev(errors, _Windows(np.arange(errors.shape[0])))


def _side(level, n=256, sd=0.05, seed=0, actions=("walking", "eating")):
    rng = np.random.default_rng(seed)
    return {("h36m", a): _ev(level + sd * rng.standard_normal((n, 10))) for a in actions}


def test_the_gap_is_worse_minus_better_averaged_over_actions_with_an_interval():
    g = gap(side(_side(0.5)), side(_side(0.6, seed=1)))
    assert abs(g["difference"] - 0.1) < 0.01 and g["ci_low"] < g["difference"] < g["ci_high"]
    assert g["actions"] == 2 and g["windows"] == 256 and g["seeds"] == 1 and np.isnan(g["seed_sd"])
    assert verdict(g) == ("holds", "")
    reverse = gap(side(_side(0.6, seed=1)), side(_side(0.5)))
    assert verdict(reverse) == ("contradicted", "")


def test_eight_noisy_windows_leave_a_small_gap_unresolved():
    g = gap(side(_side(0.50, n=8, sd=0.3)), side(_side(0.51, n=8, sd=0.3, seed=1)))
    assert g["ci_low"] < 0 < g["ci_high"]
    assert verdict(g) == ("unresolved", "the window interval contains 0")


def test_seeds_that_disagree_leave_it_unresolved():
    # seed 0 of the better side is clearly better, seed 1 clearly worse: the windows alone
    # would call the mean a win
    better = side(_side(0.40), _side(0.62, seed=2))
    g = gap(better, side(_side(0.55, seed=1)))
    assert g["seeds"] == 2 and g["seed_min"] < 0 < g["seed_max"] and g["seed_sd"] > 0.1
    assert g["ci_low"] > 0 and verdict(g) == ("unresolved", "the seeds disagree")


def test_a_side_behind_zero_velocity_cannot_win_a_comparison():
    g = gap(side(_side(0.5)), side(_side(0.8, seed=1)))
    assert verdict(g, (0.2, -0.1)) == ("unresolved", "a side is not ahead of zero-velocity")


def test_sides_on_different_windows_are_refused():
    a, b = _side(0.5), _side(0.6)
    b[("h36m", "walking")].windows.starts = b[("h36m", "walking")].windows.starts + 1
    with pytest.raises(ValueError, match="different windows"):
        gap(side(a), side(b))


def _row(claim="A beats B", dataset="h36m", difference=0.1, lo=0.05, hi=0.15, why=""):
    g = dict(difference=difference, ci_low=lo, ci_high=hi, seeds=3, seed_sd=0.01, seed_min=0.08,
             seed_max=0.12, actions=11, windows=256)
    return claims.row(claim, "Table 1(a)", dataset, "MoF25", "A", "B", paper_difference=0.2,
                      paper_over="our 11 actions", srnn8=dict(g, difference=0.3), win256=g,
                      budgets=("A 1,000", "B 2,000"), ahead=(0.3, 0.2), notebook="02", why=why)


def test_the_ledger_gathers_every_notebook_and_the_readme_block_follows_it(tmp_path):
    (tmp_path / "tables").mkdir()
    claims.frame([_row(), _row(dataset="cmu", lo=-0.02)]).to_csv(tmp_path / "tables" / "claims_02.csv", index=False)
    claims.frame([_row("C beats D", why="D is not trained")]).to_csv(tmp_path / "tables" / "claims_08.csv", index=False)
    ledger = claims.gather(tmp_path)
    assert list(ledger.verdict) == ["holds", "unresolved", "unresolved"]
    assert claims.counts(ledger) == {"holds": 1, "contradicted": 0, "unresolved": 2}
    assert "**holds**" in claims.sentence(next(ledger.itertuples()))
    md = claims.to_markdown(ledger)
    assert "3 comparisons the paper draws: 1 hold, 0 are contradicted, 2 are unresolved" in md
    readme = f"# x\n\n{claims.README_BEGIN}\nSTALE\n{claims.README_END}\n\nrest\n"
    new = claims.with_glance(readme, ledger)
    assert "STALE" not in new and new.endswith("rest\n")
    assert "| A beats B | Table 1(a) | h36m: holds, cmu: unresolved (the window interval contains 0) |" in new
    assert claims.with_glance(new, ledger) == new
    with pytest.raises(ValueError, match="claims:begin"):
        claims.with_glance("# no block\n", ledger)
    old = claims.frame([_row()]).drop(columns=["kind"])
    old.to_csv(tmp_path / "tables" / "claims_05.csv", index=False)
    with pytest.raises(DataError, match="claims_05.csv: no column kind .*re-run notebook 05"):
        claims.gather(tmp_path)


def test_the_committed_readme_shows_the_committed_ledger():
    from skelrepro.reporting.provenance import REPO
    path = REPO / "results" / "tables" / "claims.csv"
    if not path.is_file():
        pytest.skip("results/tables/claims.csv is written by the cpu regeneration (notebook 06)")
    readme = (REPO / "README.md").read_text()
    ledger = pd.read_csv(path).fillna({"why": ""})
    assert claims.with_glance(readme, ledger) == readme, "README's claims block is stale: regenerate it"
    assert len(readme.splitlines()) <= 150, "README.md runs past 150 lines with its claims block"


def test_a_comparable_claim_holds_inside_the_band_and_fails_outside_it():
    base = dict(seeds=1, seed_min=np.nan, seed_max=np.nan, actions=2)
    inside = dict(base, difference=0.002, ci_low=-0.01, ci_high=0.012)
    assert verdict(inside, kind="comparable") == ("holds", "")
    assert verdict(inside)[0] == "unresolved"  # the same gap does not make one beat the other
    apart = dict(base, difference=0.08, ci_low=0.05, ci_high=0.11)
    assert verdict(apart, kind="comparable") == ("contradicted", "")
    edge = dict(base, difference=0.015, ci_low=0.005, ci_high=0.025)
    assert verdict(edge, kind="comparable")[0] == "unresolved"
    assert verdict(dict(base, difference=-0.005, ci_low=-0.015, ci_high=0.004), kind="no better")[0] == "holds"
    with pytest.raises(ValueError, match="unknown kind"):
        verdict(inside, kind="better")


def test_an_unmeasured_margin_or_non_finite_errors_never_hold():
    g = dict(difference=0.1, ci_low=0.05, ci_high=0.15, seeds=1, seed_min=0.1, seed_max=0.1, actions=2)
    assert verdict(g, (np.nan, -1.0)) == ("unresolved", "the margin over zero-velocity was not measured")
    assert verdict(g, (1.0, np.nan))[0] == "unresolved"
    assert verdict(dict(g, ci_high=np.nan)) == ("unresolved", "errors that are not finite")


def test_results_are_never_published_from_uncommitted_sources(monkeypatch):
    from skelrepro import reproduce
    from skelrepro.data.io import DataError
    monkeypatch.setattr(reproduce, "dirty_sources", lambda: ["skelrepro/eval/metrics.py"])
    with pytest.raises(DataError, match="commit or stash first: skelrepro/eval/metrics.py"):
        reproduce.run("smoke", None, "results")
    monkeypatch.setattr(reproduce, "dirty_sources", lambda: None)
    with pytest.raises(DataError, match="git cannot tell"):
        reproduce.run("smoke", None, "results")
