"""Reading a reduced budget off a validation curve (experiments.evaldata.budget_reading)."""
import math

import pandas as pd
import pytest

from skelrepro.experiments.evaldata import budget_reading


def _curve(points, label="C-RNN (walking)", level=1.3):
    rows = [dict(label=label, split=split, iteration=it, action="average", metric="MoF10",
                 value=v + (0.2 if split == "train" else 0.0))
            for split in ("train", "val") for it, v in points]
    rows += [dict(label="zero-velocity", split=split, iteration=None, action="average",
                  metric="MoF10", value=level) for split in ("train", "val")]
    return pd.DataFrame(rows)


def test_a_budget_is_read_on_the_held_out_windows():
    curve = _curve([(500, 1.2), (2_000, 0.90), (4_000, 0.91), (10_000, 0.84), (15_000, 0.86)])
    r = budget_reading(curve.sample(frac=1, random_state=0), 2_000)  # row order does not matter
    assert r["model"] == "C-RNN (walking)" and r["metric"] == "MoF10"
    assert r["at budget"] == pytest.approx(0.90)  # the validation value, not training's 1.10
    assert (r["lowest"], r["lowest at"]) == (pytest.approx(0.84), 10_000)
    assert (r["last at"], r["at last"]) == (15_000, pytest.approx(0.86))
    assert r["left"] == pytest.approx(0.06)
    assert r["zero-velocity"] == pytest.approx(1.3)


def test_a_budget_off_the_curve_reads_as_missing_and_two_models_are_refused():
    curve = _curve([(500, 1.2), (1_000, 1.0)])
    r = budget_reading(curve, 3)
    assert math.isnan(r["at budget"]) and math.isnan(r["left"]) and r["lowest at"] == 1_000
    both = pd.concat([curve, _curve([(500, 1.1)], label="RRNN (walking)")])
    with pytest.raises(ValueError, match="one model"):
        budget_reading(both, 500)
