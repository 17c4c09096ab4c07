"""The validation split: held-out training sequences, never the test files."""
from __future__ import annotations

import numpy as np
import pytest

from skelrepro.data.dataset import load, normalization_stats
from skelrepro.data.io import DataError, find_motion_file, read_motion_file
from skelrepro.data.specs import CMU, H36M
from skelrepro.eval.evaluation import evaluate
from skelrepro.eval.protocol import SOURCE_LEN, split_windows, window_frames
from skelrepro.models.zero_velocity import zero_velocity
from skelrepro.training.runs import RunConfig, load_for_run
from skelrepro.training.sampler import TrainSampler


@pytest.mark.parametrize("spec", [H36M, CMU], ids=lambda s: s.name)
def test_first_training_sequence_of_each_action_is_held_out(synthetic_root, spec):
    full = load(spec, synthetic_root, spec.actions[:2], stats="pooled")
    held = load(spec, synthetic_root, spec.actions[:2], stats="pooled", holdout=True)
    for action in spec.actions[:2]:
        first = next(s for s in full.train_ids(action))
        assert [s for s in held.val if s[1] == action] == [first]
        assert first not in held.train
        np.testing.assert_array_equal(held.val[first], full.train[first])
        assert set(held.train_ids(action)) == set(full.train_ids(action)) - {first}
    assert held.test.keys() == full.test.keys()


def test_statistics_leave_the_held_out_sequences_out(synthetic_root):
    held = load(CMU, synthetic_root, "walking", holdout=True)
    kept = [read_motion_file(find_motion_file(CMU.stem(held.folder, s)), CMU.n_cols)
            for s in held.train]
    mean, std, _ = normalization_stats(np.concatenate(kept))
    np.testing.assert_allclose(held.mean, mean)
    np.testing.assert_allclose(held.std, std)
    assert not np.allclose(held.mean, load(CMU, synthetic_root, "walking").mean)


def test_a_holdout_run_trains_on_the_rest(synthetic_root):
    run = RunConfig("cmu", "walking", 25, holdout=True)
    data = load_for_run(run, synthetic_root)
    sampler = TrainSampler(data, "walking", 25, seed=0)
    assert set(sampler.ids) == set(data.train) and not set(sampler.ids) & set(data.val)


def test_split_windows_are_fixed_and_come_from_the_held_out_sequences(synthetic_root):
    data = load(CMU, synthetic_root, "walking", holdout=True)
    w = split_windows(data, "walking", 25)
    assert 0 < len(w) <= 64 and w.protocol == "val"
    assert set(w.seqs) <= set(data.val)
    again = split_windows(data, "walking", 25)
    np.testing.assert_array_equal(w.starts, again.starts)
    frames = window_frames(data, w)
    for k, (s, v) in enumerate(zip(w.seqs, w.starts)):
        assert v + SOURCE_LEN + 25 < len(data.val[s])
        np.testing.assert_array_equal(frames[k], data.val[s][v : v + SOURCE_LEN + 25])
    ev = evaluate(data, "walking", "val", 25, zero_velocity)
    assert ev.errors.shape == (len(w), 25) and np.isfinite(ev.errors).all()
    fit = split_windows(data, "walking", 25, "train")
    assert set(fit.seqs) <= set(data.train) and len(fit) == 64
    np.testing.assert_array_equal(window_frames(data, fit)[0],
                                  data.train[fit.seqs[0]][fit.starts[0] : fit.starts[0] + 75])


def test_validation_needs_held_out_data(synthetic_root):
    with pytest.raises(DataError, match="holdout=True"):
        split_windows(load(CMU, synthetic_root, "walking"), "walking", 25)


def test_holdout_leaves_existing_run_keys_alone():
    # keys of runs filled before the split existed: changing them would orphan every cache
    assert RunConfig("h36m", "walking", 25).key("d") == "85688c39b6af0cee"
    assert RunConfig("cmu", "all", 25, noise_std=0.3).key("manifest-x") == "91e8697872a16e08"
    assert RunConfig("cmu", "all", 25, holdout=True).key("d") != RunConfig("cmu", "all", 25).key("d")
    # one key per set of rates, however it is spelt
    assert RunConfig("h36m", "walking", 25, train_rates=[2]).key("d") == "85688c39b6af0cee"
    assert (RunConfig("cmu", "all", 25, train_rates=(3, 2, 1)).key("d")
            == RunConfig("cmu", "all", 25, train_rates=(1, 2, 3)).key("d"))


def test_speed_augmentation_adds_each_file_at_the_other_rates(synthetic_root):
    plain = load(CMU, synthetic_root, "walking")
    aug = load(CMU, synthetic_root, "walking", train_rates=(1, 2, 3))
    assert aug.train.keys() == plain.train.keys()
    assert set(aug.resampled) == {(s, r) for s in plain.train for r in (1, 3)}
    for (seq, rate), frames in aug.resampled.items():
        full = read_motion_file(find_motion_file(CMU.stem(aug.folder, seq)), CMU.n_cols)
        np.testing.assert_array_equal(frames, full[::rate])
    np.testing.assert_array_equal(aug.mean, plain.mean)  # statistics stay at the standard rate
    sampler = TrainSampler(aug, "walking", 25, seed=0)
    assert len(sampler.seqs) == len(plain.train) + len(aug.resampled) - len(sampler.skipped)
    assert len(TrainSampler(plain, "walking", 25, seed=0).seqs) == len(plain.train)
    with pytest.raises(DataError, match="standard 2"):
        load(CMU, synthetic_root, "walking", train_rates=(1, 3))


def test_resampled_sequences_too_short_for_a_window_are_left_out(synthetic_root):
    aug = load(CMU, synthetic_root, "walking", train_rates=(2, 40))
    sampler = TrainSampler(aug, "walking", 25, seed=0)
    assert sampler.skipped == list(aug.resampled)  # 1/40 of a file is shorter than 75 frames
    assert sampler.batch(4).shape == (4, SOURCE_LEN + 25, aug.dim)


def test_sampler_draws_windows_of_the_familys_length(synthetic_root):
    data = load(H36M, synthetic_root, "walking")
    short = TrainSampler(data, "walking", 10, seed=0, source_len=10)
    assert short.batch(3).shape == (3, 20, data.dim)
    long = TrainSampler(data, "walking", 10, seed=0)
    assert long.batch(3).shape == (3, SOURCE_LEN + 10, data.dim)
