"""The Euler-angle error of the motion-prediction literature, vectorized in float64.

A port of the SRNN / Martinez evaluation (docs/protocol.md#the-error-metric) with the CSS
differences for CMU (docs/protocol.md#cmu-differences) selected by
:class:`~skelrepro.data.specs.EulerSpec`. All functions take arrays with
arbitrary leading axes (windows, frames, ...) and loop over nothing but those axes' items
in numpy.
"""
from __future__ import annotations

import numpy as np

from skelrepro.data.specs import EulerSpec

FLOAT32_EPS = float(np.finfo(np.float32).eps)

#: Reported horizons in ms and the 0-based 25 fps frame they refer to ((t + 1) * 40 ms).
HORIZONS_MS = (80, 160, 240, 320, 400, 560, 1000)


def horizon_frame(ms: int) -> int:
    return ms // 40 - 1


def _rodrigues(r: np.ndarray, eps_mode: str) -> tuple[np.ndarray, ...]:
    """The unit axis (ax, ay, az), sin(theta) and 1 - cos(theta) of exp-maps (..., 3)."""
    theta = np.sqrt((r * r).sum(axis=-1))
    denom = theta + FLOAT32_EPS if eps_mode == "add" else np.maximum(theta, FLOAT32_EPS)
    ax, ay, az = np.moveaxis(r, -1, 0) / denom
    return ax, ay, az, np.sin(theta), 1.0 - np.cos(theta)


def expmap_to_rotmat(r: np.ndarray, eps_mode: str = "add") -> np.ndarray:
    """Rodrigues' formula: (..., 3) exp-maps -> (..., 3, 3) rotation matrices,
    R = I + sin(theta) K + (1 - cos(theta)) K^2 with K the cross-product matrix of the axis,
    written out entry by entry (K^2 = a a^T - |a|^2 I): the matrix form's numbers to within
    2e-16, ~1.7x faster (benchmarks/metric_speed.py; the metric is most of an evaluation).

    ``eps_mode`` "add" divides by theta + eps (Martinez); "max" by max(theta, eps) (CSS).
    """
    ax, ay, az, s, c = _rodrigues(r, eps_mode)
    xy, xz, yz = c * (ax * ay), c * (ax * az), c * (ay * az)
    sx, sy, sz = s * ax, s * ay, s * az
    out = np.empty(r.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1.0 - c * (ay * ay + az * az)
    out[..., 0, 1] = xy - sz
    out[..., 0, 2] = xz + sy
    out[..., 1, 0] = xy + sz
    out[..., 1, 1] = 1.0 - c * (ax * ax + az * az)
    out[..., 1, 2] = yz - sx
    out[..., 2, 0] = xz - sy
    out[..., 2, 1] = yz + sx
    out[..., 2, 2] = 1.0 - c * (ax * ax + ay * ay)
    return out


def rotmat_to_euler(rot: np.ndarray) -> np.ndarray:
    """SRNN's RotMat2Euler: (..., 3, 3) -> (..., 3), gimbal cases by exact equality."""
    return _euler(rot[..., 0, 0], rot[..., 0, 1], rot[..., 0, 2], rot[..., 1, 2], rot[..., 2, 2])


def _euler(r00, r01, r02, r12, r22) -> np.ndarray:
    """RotMat2Euler from the five entries it reads."""
    pos_gimbal = r02 == 1.0
    neg_gimbal = r02 == -1.0
    regular = ~(pos_gimbal | neg_gimbal)
    with np.errstate(divide="ignore", invalid="ignore"):
        e2 = -np.arcsin(np.clip(r02, -1.0, 1.0))
        c2 = np.cos(e2)
        e1 = np.arctan2(r12 / c2, r22 / c2)
        e3 = np.arctan2(r01 / c2, r00 / c2)
    delta = np.arctan2(r01, r02)
    e1 = np.where(regular, e1, delta)  # E1 = delta -/+ E3 with E3 = 0 in both gimbal cases
    e2 = np.where(regular, e2, np.where(neg_gimbal, np.pi / 2, -np.pi / 2))
    e3 = np.where(regular, e3, 0.0)
    return np.stack([e1, e2, e3], axis=-1)


def expmap_to_euler_angles(r: np.ndarray, eps_mode: str = "add") -> np.ndarray:
    """rotmat_to_euler(expmap_to_rotmat(r)), bit for bit, computing only the five entries
    of the matrix that the conversion reads."""
    ax, ay, az, s, c = _rodrigues(r, eps_mode)
    return _euler(1.0 - c * (ay * ay + az * az), c * (ax * ay) - s * az, c * (ax * az) + s * ay,
                  c * (ay * az) - s * ax, 1.0 - c * (ax * ax + ay * ay))


def expmap_to_euler(x: np.ndarray, spec: EulerSpec) -> np.ndarray:
    """Convert every exp-map triplet of raw frames (..., C) to Euler angles (copy)."""
    out = np.array(x, dtype=np.float64, copy=True)
    start = spec.first_triplet
    n = (out.shape[-1] - start) // 3
    trip = out[..., start : start + 3 * n].reshape(out.shape[:-1] + (n, 3))
    euler = expmap_to_euler_angles(trip, spec.rodrigues_eps)
    out[..., start : start + 3 * n] = euler.reshape(out.shape[:-1] + (3 * n,))
    return out


def euler_errors(
    pred: np.ndarray,
    target: np.ndarray,
    spec: EulerSpec,
    observed: np.ndarray | None = None,
    dims: np.ndarray | None = None,
) -> np.ndarray:
    """Per-window, per-frame Euler error (W, T) in radians.

    pred, target: raw exp-map frames (W, T, C) (un-normalized). ``observed`` (W, S, C) are
    the window's observed GT frames, needed where the dim selection spans the whole window
    (CMU). ``dims`` restricts the error to a subset of the C columns (per-part error).
    """
    return euler_part_errors(pred, target, spec, observed, [dims])[0]


def euler_part_errors(
    pred: np.ndarray,
    target: np.ndarray,
    spec: EulerSpec,
    observed: np.ndarray | None,
    dim_sets: list[np.ndarray | None],
) -> list[np.ndarray]:
    """``euler_errors(..., dims=d)`` for every ``d`` of ``dim_sets`` (None: every column),
    with one Euler conversion instead of one per set."""
    gt = expmap_to_euler(target, spec)
    pr = expmap_to_euler(pred, spec)
    gt[..., :6] = 0.0
    if spec.zero_prediction_globals:
        pr[..., :6] = 0.0
    if spec.std_over_window:
        if observed is None:
            raise ValueError("this metric selects dims over the whole window: pass observed")
        ob = expmap_to_euler(observed, spec)
        ob[..., :6] = 0.0
        selected = np.concatenate([ob, gt], axis=-2).std(axis=-2) > 1e-4
    else:
        selected = gt.std(axis=-2) > 1e-4  # (W, C)
    diff = (gt - pr) ** 2
    out = []
    for dims in dim_sets:
        mask = selected
        if dims is not None:
            subset = np.zeros(selected.shape[-1], dtype=bool)
            subset[np.asarray(dims)] = True
            mask = selected & subset
        sq = np.where(mask[..., None, :], diff, 0.0)
        out.append(np.sqrt(sq.sum(axis=-1)))
    return out


def summarize(frame_errors: np.ndarray) -> dict[str, float]:
    """Mean over windows -> the standard horizons (where within T) and MoF over all T frames.

    ``frame_errors``: (W, T). Keys: '80ms', ..., and 'MoF10' or 'MoF25' (MoF{T}).
    """
    curve = frame_errors.mean(axis=0)
    t = len(curve)
    out = {f"{ms}ms": float(curve[horizon_frame(ms)]) for ms in HORIZONS_MS if horizon_frame(ms) < t}
    out[f"MoF{t}"] = float(curve.mean())
    return out


def table_aggregate(values: list[float]) -> tuple[float, float]:
    """Mean and sample std (ddof 1) over actions, as the paper's 'Average/SD' column."""
    arr = np.asarray(values, dtype=np.float64)
    return float(arr.mean()), float(arr.std(ddof=1)) if len(arr) > 1 else float("nan")


SHORT_METRICS = ("80ms", "160ms", "240ms", "320ms", "400ms", "MoF10")
LONG_METRICS = ("560ms", "1000ms", "MoF25")
TABLE2_METRICS = ("80ms", "160ms", "240ms", "320ms", "400ms")
