"""The Euler-angle error, cross-checked against an independent formulation (scipy)."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skelrepro.data.dataset import load
from skelrepro.data.specs import CMU, H36M
from skelrepro.eval.evaluation import evaluate
from skelrepro.eval import metrics
from skelrepro.eval.metrics import (euler_errors, expmap_to_euler, expmap_to_rotmat,
                                    rotmat_to_euler, summarize, table_aggregate)
from skelrepro.models.zero_velocity import zero_velocity

rng = np.random.RandomState(0)


def test_rodrigues_matches_scipy():
    r = rng.normal(0, 1.5, (500, 3))
    np.testing.assert_allclose(expmap_to_rotmat(r), Rotation.from_rotvec(r).as_matrix(), atol=1e-6)
    assert np.allclose(expmap_to_rotmat(np.zeros((1, 3))), np.eye(3))


def test_euler_convention_matches_scipy():
    """RotMat2Euler returns (a, b, c) for R = (Rz(c) Ry(b) Rx(a))^T."""
    a, c = rng.uniform(-np.pi, np.pi, (2, 1000))
    b = rng.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, 1000)
    mats = Rotation.from_euler("ZYX", np.stack([c, b, a], 1)).as_matrix().transpose(0, 2, 1)
    np.testing.assert_allclose(rotmat_to_euler(mats), np.stack([a, b, c], 1), atol=1e-9)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_gimbal_cases_follow_the_reference(sign):
    """At R[0,2] = +-1 the SRNN routine takes delta = atan2(R[0,1], R[0,2]); R[0,1] is then 0,
    so E1 is 0 or pi whatever the rotation: a quirk of the reference, ported as is."""
    t = 0.7
    s, c = np.sin(t), np.cos(t)
    mat = np.array([[0, 0, sign], [s, c, 0], [-sign * c, sign * s, 0]])
    assert np.isclose(np.linalg.det(mat), 1) and mat[0, 2] == sign
    e = rotmat_to_euler(mat[None])[0]
    assert e.tolist() == [0.0 if sign > 0 else np.pi, -sign * np.pi / 2, 0.0]
    nearly = Rotation.from_euler("ZYX", [0.3, -sign * (np.pi / 2 - 1e-7), 0.2]).as_matrix().T
    assert abs(abs(rotmat_to_euler(nearly[None])[0, 1]) - np.pi / 2) < 1e-6  # regular branch


@pytest.mark.parametrize("eps_mode", ["add", "max"])
def test_the_five_entry_conversion_is_the_matrix_routes_bit_for_bit(eps_mode):
    r = np.concatenate([rng.normal(0, 1.5, (4000, 3)), np.zeros((3, 3)), [[0.0, np.pi / 2, 0.0]],
                        rng.normal(0, 1e-9, (5, 3))])
    got = metrics.expmap_to_euler_angles(r, eps_mode)
    assert np.array_equal(got, rotmat_to_euler(expmap_to_rotmat(r, eps_mode)), equal_nan=True)
    assert not np.array_equal(got, metrics.expmap_to_euler_angles(r * 1.001, eps_mode))


def _reference_errors(pred, gt):
    """Per-window loop over triplets with scipy: the protocol text, written plainly."""
    out = np.zeros(pred.shape[:2])
    for w in range(pred.shape[0]):
        eg, ep = gt[w].copy(), pred[w].copy()
        for k in range(3, 99, 3):
            for src, dst in ((gt[w], eg), (pred[w], ep)):
                mats = Rotation.from_rotvec(src[:, k:k + 3]).as_matrix().transpose(0, 2, 1)
                dst[:, k:k + 3] = Rotation.from_matrix(mats).as_euler("ZYX")[:, ::-1] * [1, 1, 1]
        eg[:, :6] = 0
        idx = np.flatnonzero(eg.std(axis=0) > 1e-4)
        out[w] = np.sqrt(((eg[:, idx] - ep[:, idx]) ** 2).sum(axis=1))
    return out


def test_euler_errors_match_reference():
    gt = rng.normal(0, 0.5, (4, 10, 99))
    pred = gt + rng.normal(0, 0.1, gt.shape)
    gt[:, :, 10:12] = 0.0  # some constant columns, excluded by the std rule
    ours = euler_errors(pred, gt, H36M.euler)
    ref = _reference_errors(pred, gt)
    np.testing.assert_allclose(ours, ref, atol=1e-5)  # only theta + eps vs theta differs


def test_error_basics():
    gt = rng.normal(0, 0.3, (3, 25, 99))
    assert np.all(euler_errors(gt, gt, H36M.euler) == 0)
    moved = gt.copy()
    moved[:, :, 0:6] += 5.0  # root translation and rotation are never scored
    assert np.allclose(euler_errors(moved, gt, H36M.euler), 0)
    e = euler_errors(gt + 0.05, gt, H36M.euler)
    s = summarize(e)
    assert list(s) == ["80ms", "160ms", "240ms", "320ms", "400ms", "560ms", "1000ms", "MoF25"]
    assert s["80ms"] == pytest.approx(e.mean(0)[1]) and s["MoF25"] == pytest.approx(e.mean())
    assert list(summarize(e[:, :10])) == ["80ms", "160ms", "240ms", "320ms", "400ms", "MoF10"]


def test_cmu_flavour_needs_the_whole_window():
    gt = rng.normal(0, 0.3, (2, 10, 117))
    with pytest.raises(ValueError, match="observed"):
        euler_errors(gt, gt, CMU.euler)
    obs = rng.normal(0, 0.3, (2, 50, 117))
    assert np.all(euler_errors(gt, gt, CMU.euler, observed=obs) == 0)
    assert expmap_to_euler(gt, CMU.euler)[..., :3].std() > 0  # CMU converts triplet 0 too


def test_table_aggregate_uses_sample_std():
    mean, std = table_aggregate([1.0, 2.0, 3.0])
    assert mean == 2.0 and std == pytest.approx(1.0)


ZERO_VELOCITY = {  # docs/protocol.md#the-error-metric: 80 160 320 400 560 1000 MoF10 MoF25
    "walking": (0.39, 0.68, 0.99, 1.15, 1.35, 1.32, 0.755, 1.104),
    "eating": (0.27, 0.48, 0.73, 0.86, 1.04, 1.38, 0.551, 0.905),
    "smoking": (0.26, 0.48, 0.97, 0.95, 1.02, 1.69, 0.625, 0.991),
}


@pytest.mark.realdata
@pytest.mark.parametrize("action", list(ZERO_VELOCITY))
def test_zero_velocity_reproduces_martinez(real_root, action):
    data = load(H36M, real_root, action)
    short = evaluate(data, action, "srnn8", 10, zero_velocity).summary()
    long = evaluate(data, action, "srnn8", 25, zero_velocity).summary()
    ours = [short["80ms"], short["160ms"], short["320ms"], short["400ms"],
            long["560ms"], long["1000ms"], short["MoF10"], long["MoF25"]]
    for got, want in zip(ours, ZERO_VELOCITY[action]):
        decimals = len(str(want).split(".")[1])
        assert round(got, decimals) == want, (action, got, want)


def test_part_errors_in_one_conversion_are_those_of_one_call_per_part():
    from skelrepro.data.parts import get_partition
    from skelrepro.data.specs import get_spec
    from skelrepro.eval.metrics import euler_errors, euler_part_errors
    rng = np.random.default_rng(3)
    for dataset in ("h36m", "cmu"):
        spec = get_spec(dataset)
        cols = {"h36m": 99, "cmu": 117}[dataset]  # raw exp-map columns
        target, pred, observed = (rng.normal(0, 0.5, (4, n, cols)) for n in (10, 10, 50))
        partition = get_partition(dataset, "five")
        dims = [partition.metric_dims(g) for g in range(len(partition.names))]
        together = euler_part_errors(pred, target, spec.euler, observed, dims)
        for d, errs in zip(dims, together):
            assert np.array_equal(errs, euler_errors(pred, target, spec.euler, observed, d))
