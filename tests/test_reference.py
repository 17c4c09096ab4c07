"""The store's reference files: what the data alone gives (zero-velocity, the nearest
neighbour, the windows, the data's description), so that a reader without the data sees
the same tables, and a damaged or missing file is named."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from skelrepro.analysis import baselines, cmu_gap, headline
from skelrepro.experiments import evaldata
from skelrepro.experiments.context import context
from skelrepro.experiments.fill import fill
from skelrepro.experiments.reference import Reference, reference_root
from skelrepro.store.record import StoreError


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("reference")


@pytest.mark.slow
def test_the_data_tables_are_the_same_read_back_without_the_data(out):
    ctx = context("smoke", None, out_dir=str(out), jobs=1)
    made = (evaldata.zero_velocity_table(ctx, ctx.profile.protocols), *baselines.nearest(ctx),
            cmu_gap.split_table(ctx), evaldata.frame_rate_table(ctx))
    bare = context("smoke", False, out_dir=str(out), jobs=1)
    assert bare.root is None and (bare.data_id, bare.avail, bare.own) == (ctx.data_id, ctx.avail, ctx.own)
    read = (evaldata.zero_velocity_table(bare, bare.profile.protocols), *baselines.nearest(bare),
            cmu_gap.split_table(bare), evaldata.frame_rate_table(bare))
    for a, b in zip(made, read):
        pd.testing.assert_frame_equal(a, b)
    assert len(made[0]) and len(made[1]) and len(made[3])
    assert bare.provenance("t")["data"] == ctx.provenance("t")["data"]


@pytest.mark.slow
def test_a_table_of_records_is_the_same_without_the_data():
    """SkelNet's Table 1(a) and Figure 2's claim (its pairing check compares window starts)
    from the session's smoke store, with the data and with the store alone."""
    ctx = context("smoke", None, jobs=2)
    fill(ctx, None, ("skelnet",), log=lambda m: None)
    budget = ctx.profile.budget("skelnet")
    made = headline.skelnet_table(ctx, "table1a", budget, ctx.profile.protocols, ("MoF25",))[0]
    claim = headline.ledger_rows(ctx, budget)
    bare = context("smoke", False, jobs=2)
    pd.testing.assert_frame_equal(made, headline.skelnet_table(bare, "table1a", budget, bare.profile.protocols,
                                                               ("MoF25",))[0])
    assert headline.ledger_rows(bare, budget) == claim and claim
    ev = bare.results.evaluation(bare.runs("table1a")[0], budget, "srnn8", bare.avail["h36m"][0])
    with pytest.raises(StoreError, match="needs the data folder"):
        ev.observed
    assert not bare.needs_data("the animation")


def test_without_the_data_a_missing_reference_is_named(out, tmp_path):
    context("smoke", None, out_dir=str(tmp_path), jobs=1).keep_card()  # the data's description only
    bare = context("smoke", False, out_dir=str(tmp_path), jobs=1)
    path = bare.reference.path("h36m-walking")
    with pytest.raises(StoreError, match=rf"{path}: this evaluation of h36m/walking was never written .*--data"):
        bare.reference.zero_velocity("h36m", "walking", "srnn8", 25)
    assert not path.exists()  # nothing half-written


def test_a_damaged_reference_file_is_refused_in_one_line(out):
    ctx = context("smoke", None, out_dir=str(out), jobs=1)
    ctx.reference.zero_velocity("h36m", "walking", "srnn8", 10)
    path = ctx.reference.path("h36m-walking")
    path.write_bytes(path.read_bytes()[:-40])
    fresh = Reference(ctx, out / "store" / "smoke")
    with pytest.raises(StoreError) as err:
        fresh.zero_velocity("h36m", "walking", "srnn8", 10)
    assert str(path) in str(err.value) and "delete it and run the notebook with --data" in str(err.value)
    assert "\n" not in str(err.value)
    path.unlink()  # made again from the data
    assert fresh.zero_velocity("h36m", "walking", "srnn8", 10).errors.shape == (8, 10)


def test_a_store_without_a_data_description_is_named(tmp_path):
    context("smoke", None, out_dir=str(tmp_path), jobs=1)  # a context alone writes nothing
    assert not (tmp_path / "store").exists()
    with pytest.raises(StoreError, match=f"{reference_root(tmp_path / 'store' / 'smoke')}: .* holds none"):
        context("smoke", False, out_dir=str(tmp_path), jobs=1)


def test_two_writers_keep_each_others_entries(tmp_path):
    """Two processes that opened one reference file before either wrote it: each write
    keeps what the other wrote meanwhile."""
    ctx = context("smoke", None, out_dir=str(tmp_path), jobs=1)
    folder = tmp_path / "store" / "smoke"
    a, b = Reference(ctx, folder), Reference(ctx, folder)
    b._file("h36m-eating")  # b holds the file as it was: absent
    clean = a.zero_velocity("h36m", "eating", "srnn8", 10)
    noisy = b.zero_velocity("h36m", "eating", "srnn8", 10, noise=0.1)
    c = Reference(ctx, folder)
    assert {e["noise"] for e in c._file("h36m-eating").find(kind="errors")} == {0.0, 0.1}
    assert np.array_equal(c.zero_velocity("h36m", "eating", "srnn8", 10).errors, clean.errors)
    assert np.array_equal(c.zero_velocity("h36m", "eating", "srnn8", 10, noise=0.1).errors, noisy.errors)
    assert not np.array_equal(clean.errors, noisy.errors)


def test_without_the_data_a_missing_record_is_not_trained(tmp_path):
    context("smoke", None, out_dir=str(tmp_path), jobs=1).keep_card()
    bare = context("smoke", False, out_dir=str(tmp_path), jobs=1)
    with pytest.raises(StoreError, match=r"records of crnn_curve are missing .* needs the data: run with --data"):
        bare.train("crnn_curve")


def test_zero_velocity_s_forecast_is_made_again_where_the_data_is_at_hand(out):
    """The animations show zero-velocity's frames: with the data they are the last observed
    frame held, as scoring made them; without it there are none to show."""
    ctx = context("smoke", None, out_dir=str(out), jobs=1)
    ev = ctx.reference.zero_velocity("h36m", "eating", "srnn8", 10)
    assert ev.pred.shape == ev.target.shape
    assert np.array_equal(ev.pred, np.repeat(ev.pred[:, :1], 10, axis=1))
    assert np.allclose(ev.pred[:, 0][:, ctx.reference.zero_velocity("h36m", "eating", "srnn8", 10).data.used],
                       ev.observed[:, -1][:, ev.data.used])
    assert context("smoke", False, out_dir=str(out), jobs=1).reference.zero_velocity(
        "h36m", "eating", "srnn8", 10).pred is None


def test_without_the_data_reading_the_raw_files_is_refused_by_name(tmp_path, synthetic_root):
    from skelrepro.data.io import DataError
    from skelrepro.experiments.evaldata import eval_data
    context("smoke", None, out_dir=str(tmp_path), jobs=1).keep_card()
    bare = context("smoke", False, out_dir=str(tmp_path), jobs=1)
    with pytest.raises(DataError, match=r"h36m/walking: no data folder .* --data, or .*ctx.raw_root"):
        eval_data("h36m", bare.root, "walking")
    assert eval_data("h36m", bare.raw_root("a test"), "walking").dim == 54  # the synthetic files instead

