"""Checking a reduced budget against a validation curve (evaldata.budget_reading)."""
import pandas as pd
import pytest

from skelrepro.experiments.evaldata import budget_reading, budget_table
from skelrepro.experiments.profiles import get_profile


def _curve(points, label="C-RNN (walking)", family="crnn", level=1.3):
    rows = [dict(label=label, split=split, iteration=float(it), action="average", metric="MoF10",
                 value=v + (0.2 if split == "train" else 0.0), family=family)
            for split in ("train", "val") for it, v in points]
    rows += [dict(label="zero-velocity", split=split, iteration=None, action="average",
                  metric="MoF10", value=level, family=family) for split in ("train", "val")]
    return pd.DataFrame(rows)


def test_a_budget_is_read_on_the_held_out_windows():
    curve = _curve([(500, 1.2), (2_000, 0.90), (4_000, 0.91), (10_000, 0.84), (15_000, 0.86)])
    r = budget_reading(curve.sample(frac=1, random_state=0), 2_000)  # row order does not matter
    assert r["model"] == "C-RNN (walking)" and r["metric"] == "MoF10"
    assert r["at budget"] == pytest.approx(0.90)  # the validation value, not training's 1.10
    assert r["left"] == pytest.approx(0.06)  # 0.84 at 10,000: what training on would gain
    assert (r["lowest"], r["lowest at"]) == (pytest.approx(0.84), 10_000)
    assert (r["last at"], r["at last"]) == (15_000, pytest.approx(0.86))
    assert r["zero-velocity"] == pytest.approx(1.3)


def test_a_lowest_point_before_the_budget_is_not_a_gain_left():
    r = budget_reading(_curve([(500, 0.8), (1_000, 0.9), (2_000, 1.0)]), 2_000)
    assert r["left"] == 0.0 and (r["lowest"], r["lowest at"]) == (pytest.approx(0.8), 500)
    r = budget_reading(_curve([(500, 0.8), (1_000, 0.9), (2_000, 0.85)]), 1_000)
    assert r["left"] == pytest.approx(0.05)


def test_a_curve_that_cannot_be_read_at_its_budget_is_refused():
    curve = _curve([(500, 1.2), (1_000, 1.0)])
    with pytest.raises(ValueError, match=r"no snapshot at the budget 3 \(it has 500, 1,000\)"):
        budget_reading(curve, 3)
    both = pd.concat([curve, _curve([(500, 1.1)], label="RRNN (walking)")])
    with pytest.raises(ValueError, match="one model"):
        budget_reading(both, 500)
    with pytest.raises(ValueError, match="not none"):
        budget_reading(curve[curve.iteration.isna()], 500)
    with pytest.raises(ValueError, match="two rows at one snapshot"):
        budget_reading(pd.concat([curve, curve[curve.iteration == 500]]), 500)


def test_each_family_is_read_at_the_profiles_budget_for_it():
    smoke = get_profile("smoke")
    curves = pd.concat([_curve([(5, 1.1), (10, 1.0)]),
                        _curve([(2, 1.5), (3, 1.4)], label="RRNN (walking)", family="rrnn")])
    table = budget_table(curves, smoke)
    assert list(table.model) == ["C-RNN (walking)", "RRNN (walking)"]
    assert list(table.budget) == [smoke.budget("crnn"), smoke.budget("rrnn")] == [10, 3]
    assert list(table["at budget"]) == pytest.approx([1.0, 1.4])
