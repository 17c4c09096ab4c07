"""Test-window selection (SRNN / CSS draws) and the training sampler."""
import numpy as np
import pytest

from skelrepro.data.dataset import load
from skelrepro.data.io import DataError
from skelrepro.data.specs import CMU, H36M
from skelrepro.eval.protocol import srnn_starts
from skelrepro.eval.protocol import test_windows as windows_of
from skelrepro.training.sampler import TrainSampler

WALKING_SRNN = [1087, 955, 1145, 332, 660, 304, 201, 54]


def test_walking_srnn_indices_from_lengths():
    # S5 walking: 1500 and 1261 frames at 25 fps (docs/protocol.md#the-test-windows)
    which, starts = srnn_starts([1500, 1261], 8, low=16, span=H36M.test_span(25))
    assert starts.tolist() == WALKING_SRNN and which == [0, 1] * 4


@pytest.mark.parametrize("n,t_out,expected", [
    (289, 10, [130, 102, 47, 140, 51, 33, 171, 105]),  # basketball
    (82, 10, [2, 6, 15, 12, 19, 1, 11, 9]),  # running, short test set
    (82, 25, [2, 6, 4, 3, 1, 3, 1, 4]),  # running, long: the bound depends on T
])
def test_cmu_indices_from_lengths(n, t_out, expected):
    _, starts = srnn_starts([n], 8, low=0, span=50 + t_out)
    assert starts.tolist() == expected


def test_protocol_names(synthetic_root):
    data = load(H36M, synthetic_root, "walking")
    w8 = windows_of(data, "walking", "srnn8", 25)
    w256 = windows_of(data, "walking", "win256", 25)
    every = windows_of(data, "walking", "all", 10)
    assert len(w8) == 8 and len(w256) == 256
    assert w256.starts[:8].tolist() == w8.starts.tolist()  # the same draw, continued
    n1, n2 = (len(data.test[s]) for s in data.spec.test_ids("walking"))
    assert len(every) == (n1 - 150 - 16) + (n2 - 150 - 16)
    assert w8.seqs[:2] == (("S5", "walking", 1), ("S5", "walking", 2))
    with pytest.raises(DataError, match="unknown protocol"):
        windows_of(data, "walking", "srnn16", 10)


def test_cmu_short_term_windows_can_be_drawn_like_long_term(synthetic_root):
    data = load(CMU, synthetic_root, "running")
    short, long = (windows_of(data, "running", "srnn8", t) for t in (10, 25))
    as_long = windows_of(data, "running", "srnn8", 10, span=75)
    assert as_long.starts.tolist() == long.starts.tolist()
    assert short.starts.tolist() != long.starts.tolist()
    with pytest.raises(DataError, match="shorter than a window"):
        windows_of(data, "running", "srnn8", 25, span=60)


def test_short_and_long_h36m_windows_coincide(synthetic_root):
    data = load(H36M, synthetic_root, "eating")
    assert (windows_of(data, "eating", "srnn8", 10).starts
            == windows_of(data, "eating", "srnn8", 25).starts).all()


def test_train_sampler_windows_and_determinism(synthetic_root):
    data = load(H36M, synthetic_root, "walking")
    a = TrainSampler(data, "walking", 25, seed=3)
    b = TrainSampler(data, "walking", 25, seed=3)
    x = a.batch(16)
    assert x.shape == (16, 75, 54)
    np.testing.assert_array_equal(x, b.batch(16))
    state = a.state()
    y = a.batch(16)
    a.load_state(state)
    np.testing.assert_array_equal(y, a.batch(16))


@pytest.mark.realdata
def test_real_srnn_indices(real_root):
    data = load(H36M, real_root, "walking")
    assert windows_of(data, "walking", "srnn8", 25).starts.tolist() == WALKING_SRNN
    cmu = load(CMU, real_root, "basketball")
    assert windows_of(cmu, "basketball", "srnn8", 25).starts.tolist() == [130, 102, 47, 140, 51, 33, 171, 105]
