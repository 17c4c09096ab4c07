"""Paired comparisons and the claims ledger: verdicts that could go either way."""
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skelrepro.data.io import DataError
from skelrepro.eval.compare import gap, readings_disagree, side, verdict
from skelrepro.reporting import claims


@dataclass
class _Windows:
    starts: np.ndarray


@dataclass
class _Ev:
    errors: np.ndarray
    windows: _Windows



SPREAD = (0.005, "a test's seed spread")  # weighs a one-seed gap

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
    assert verdict(g, margin=0.3, spread=SPREAD) == ("holds", "")
    reverse = gap(side(_side(0.6, seed=1)), side(_side(0.5)))
    assert verdict(reverse, margin=0.3, spread=SPREAD) == ("contradicted", "")
    assert verdict(g, margin=0.3) == ("unresolved", "one seed, and no seed spread measured for it")
    assert verdict(g, margin=0.3, spread=(0.2, "three seeds elsewhere")) == (
        "unresolved", "one seed, within the seed spread 0.200 (three seeds elsewhere)")


def test_eight_noisy_windows_leave_a_small_gap_unresolved():
    g = gap(side(_side(0.50, n=8, sd=0.3)), side(_side(0.51, n=8, sd=0.3, seed=1)))
    assert g["ci_low"] < 0 < g["ci_high"]
    assert verdict(g, margin=0.3, spread=SPREAD) == ("unresolved", "the window interval contains 0")


def test_seeds_that_disagree_leave_it_unresolved():
    # seed 0 of the better side is clearly better, seed 1 clearly worse: the windows alone
    # would call the mean a win
    better = side(_side(0.40), _side(0.62, seed=2))
    g = gap(better, side(_side(0.55, seed=1)))
    assert g["seeds"] == 2 and g["seed_min"] < 0 < g["seed_max"] and g["seed_sd"] > 0.1
    assert g["ci_low"] > 0 and verdict(g, margin=0.3) == ("unresolved", "the seeds disagree")


def test_a_subject_short_of_half_the_papers_margin_is_under_trained_and_its_foil_may_trail():
    g = gap(side(_side(0.5)), side(_side(0.8, seed=1)))
    assert verdict(g, margin=0.04, paper_margin=0.1, spread=SPREAD) == (
        "under-trained", "0.040 ahead of zero-velocity, under half the paper's 0.100")
    assert verdict(g, margin=0.05, paper_margin=0.1, spread=SPREAD) == ("holds", "")  # half is enough
    assert verdict(g, margin=-0.01, spread=SPREAD)[0] == "under-trained"  # no paper margin: ahead at all
    # the worse side 0.3 behind the better one trails zero-velocity: the claim still holds
    assert verdict(g, margin=0.2, paper_margin=0.3, spread=SPREAD)[0] == "holds"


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
    assert list(ledger.verdict) == ["holds", "unresolved", "not measured"]
    assert claims.counts(ledger) == {"holds": 1, "contradicted": 0, "unresolved": 1, "under-trained": 0,
                                     "not measured": 1}
    assert "**holds**" in claims.sentence(next(ledger.itertuples()))
    whole = claims.page(ledger)
    assert len(whole) == len(claims.catalogue()) + 3  # the three rows name no catalogue entry
    md = claims.page_markdown(whole)
    assert md.startswith("# Every claim of the paper, judged") and "## Table 3" in md
    assert f"{len(whole)} claims: **1 holds, 0 are contradicted, 1 is unresolved" in md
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
    judge = lambda g, kind="beats": verdict(g, kind, margin=0.3, spread=(0.001, "t"))  # noqa: E731
    inside = dict(base, difference=0.002, ci_low=-0.004, ci_high=0.008)
    assert judge(inside, "comparable") == ("holds", "")
    assert judge(inside)[0] == "unresolved"  # the same gap does not make one beat the other
    apart = dict(base, difference=0.08, ci_low=0.05, ci_high=0.11)
    assert judge(apart, "comparable") == ("contradicted", "")
    edge = dict(base, difference=0.008, ci_low=0.002, ci_high=0.014)
    assert judge(edge, "comparable") == ("unresolved", "the interval crosses the ±0.01 band")
    assert judge(dict(base, difference=-0.003, ci_low=-0.008, ci_high=0.002), "no better")[0] == "holds"
    assert judge(dict(base, difference=-0.03, ci_low=-0.04, ci_high=-0.02), "no better")[0] == "contradicted"
    assert judge(apart, "breaks") == judge(apart, "beats") == ("holds", "")
    with pytest.raises(ValueError, match="unknown kind"):
        judge(inside, "better")


def test_an_unmeasured_margin_or_non_finite_errors_never_hold():
    g = dict(difference=0.1, ci_low=0.05, ci_high=0.15, seeds=1, seed_min=0.1, seed_max=0.1, actions=2)
    assert verdict(g, spread=SPREAD) == ("unresolved", "the subject's margin over zero-velocity was not measured")
    assert verdict(dict(g, ci_high=np.nan), margin=1.0) == ("unresolved", "errors that are not finite")
    assert verdict(dict(g, actions=0), margin=1.0) == ("not measured", "nothing here measures it")


def test_the_eight_window_reading_is_flagged_where_it_points_against_the_verdict():
    assert readings_disagree("beats", "holds", -0.01) and not readings_disagree("beats", "holds", 0.02)
    assert readings_disagree("beats", "contradicted", 0.05)
    assert readings_disagree("comparable", "holds", 0.03) and not readings_disagree("comparable", "holds", 0.004)
    assert not readings_disagree("beats", "unresolved", -1.0) and not readings_disagree("beats", "holds", np.nan)


def test_results_are_never_published_from_uncommitted_sources(monkeypatch):
    from skelrepro import reproduce
    from skelrepro.data.io import DataError
    monkeypatch.setattr(reproduce, "dirty_sources", lambda: ["skelrepro/eval/metrics.py"])
    with pytest.raises(DataError, match="commit or stash first: skelrepro/eval/metrics.py"):
        reproduce.run("smoke", None, "results")
    monkeypatch.setattr(reproduce, "dirty_sources", lambda: None)
    with pytest.raises(DataError, match="git cannot tell"):
        reproduce.run("smoke", None, "results")


def test_the_catalogue_quotes_the_paper_briefly_and_names_its_kinds(tmp_path):
    cat = claims.catalogue()
    assert len(cat) > 50 and cat.quote.str.split().str.len().max() <= 25
    assert {"Table 1(a)", "Table 3", "Table 4", "Table 5", "Table 6", "Figure 2"} <= set(cat.section)
    paper = Path(__file__).resolve().parents[2] / "shared" / "paper" / "skelnet_aaai2019.txt"
    if paper.is_file():
        text = " ".join(paper.read_text().split()).lower()
        missing = [r.id for r in cat.itertuples() if r.quote != "(table)" and " ".join(r.quote.split()).lower() not in text]
        assert not missing, missing
    broken = cat.assign(kind=cat.kind.replace({"beats": "better"}))
    broken.to_csv(tmp_path / "c.csv", index=False)
    with pytest.raises(DataError, match=r"c.csv: kinds \['better'\]"):
        claims.catalogue(tmp_path / "c.csv")


def test_a_sentence_names_the_paper_s_sides_and_the_dataset_once():
    r = claims.frame([claims.row("CSS beats RRNN (CMU)", "Table 1(a)", "cmu", "MoF25", "CSS (ours)", "RRNN (ours)",
                                 paper_difference=0.2, paper_over="printed averages",
                                 srnn8=dict(difference=0.1, ci_low=0.0, ci_high=0.2, seeds=1, seed_sd=np.nan,
                                            seed_min=0.1, seed_max=0.1, actions=6, windows=8),
                                 win256=dict(difference=0.1, ci_low=0.05, ci_high=0.15, seeds=1, seed_sd=np.nan,
                                             seed_min=0.1, seed_max=0.1, actions=6, windows=256),
                                 budgets=("1,000", "1,000"), ahead=(0.3, 0.2), notebook="08")])
    text = claims.sentence(next(r.itertuples()))
    assert text.startswith("CSS beats RRNN (CMU): the paper has RRNN +0.200 behind CSS (printed averages)")
    assert "(cmu)" not in text and "(ours)" not in text.split(";")[0]


def test_every_catalogue_entry_names_a_comparison_some_notebook_draws():
    """A typo in the catalogue's ``ledger`` column would leave a measured claim 'not
    measured' on the page: each name must be one a notebook's ledger rows carry."""
    from skelrepro.analysis import baselines, skeltnet, studies
    from skelrepro.experiments.plan import NOISE_LEVELS
    drawn = {*studies.CLAIMS, *skeltnet.CLAIMS, *baselines.CLAIMS,
             "branches lower the error (long-term eating, Figure 2)"}
    drawn |= {f"SkelNet {'beats' if kind == 'beats' else 'is comparable with'} {m} under noise {level}"
              for level in NOISE_LEVELS for m, _, kind in baselines.NOISE_CLAIMS}
    drawn |= {f"{claim} ({NOISE_LEVELS[0]} to {NOISE_LEVELS[-1]})" for claim in baselines.CHANGE_CLAIMS}
    cat = claims.catalogue()
    named = set(cat.ledger) - {""}
    assert named <= drawn, sorted(named - drawn)
    assert len(named) >= 30 and (cat.unmeasured != "").sum() < len(cat)


def test_the_page_sets_each_catalogue_claim_beside_the_row_that_measures_it():
    cat = claims.catalogue()
    entry = cat[cat.id == "t3_branches_help_cmu"].iloc[0]
    ledger = claims.frame([_row(entry.ledger, dataset="cmu"), _row(entry.ledger, dataset="h36m", lo=-0.02)])
    whole = claims.page(ledger, cat)
    line = whole[whole.id == "t3_branches_help_cmu"].iloc[0]
    assert line.verdict == "holds" and line.ours_256 == pytest.approx(0.1) and line.notebook == "02"
    assert whole[whole.id == "t3_branches_help_h36m"].iloc[0].verdict == "unresolved"
    assert whole[whole.id == "t1a_skeltnet_beats_css_h36m"].iloc[0].why.startswith("Skel-TNet is trained short-term only")
    unmeasured = whole[whole.id == "t3_lrelu_helps_h36m"].iloc[0]
    assert unmeasured.verdict == "not measured" and "not in this results folder's ledger yet" in unmeasured.why
    assert len(whole) == len(cat)  # every ledger row here names an entry


class _Scored:
    def __init__(self, errors, starts):
        self.errors, self.windows = errors, type("Windows", (), {"starts": starts})()


def test_a_change_of_a_gap_is_a_gap_between_two_sums_of_errors():
    """summed: (CSS - SkelNet) at the top noise level minus at the bottom one, window by
    window, is the gap from SkelNet(hi) + CSS(lo) to CSS(hi) + SkelNet(lo)."""
    from skelrepro.eval.compare import gap, side, summed
    rng = np.random.default_rng(0)
    starts = np.arange(256)
    e = {k: rng.uniform(0.5, 1.5, (256, 25)) for k in ("sk_lo", "sk_hi", "cs_lo", "cs_hi")}
    s = {k: side({("h36m", "walking"): _Scored(v, starts)}) for k, v in e.items()}
    g = gap(summed(s["sk_hi"], s["cs_lo"]), summed(s["cs_hi"], s["sk_lo"]))
    by_hand = ((e["cs_hi"] - e["sk_hi"]) - (e["cs_lo"] - e["sk_lo"])).mean()
    assert g["difference"] == pytest.approx(by_hand, abs=1e-12) and g["ci_low"] < by_hand < g["ci_high"]
    moved = side({("h36m", "walking"): _Scored(e["sk_lo"], starts + 1)})
    with pytest.raises(ValueError, match="different windows"):
        summed(s["sk_hi"], moved)
