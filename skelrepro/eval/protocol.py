"""Test windows (by name) and the training-window sampler.

Named test protocols (docs/protocol.md#the-test-windows):

- ``srnn8``: the 8 windows every paper reports (Jain et al.'s SRNN seeds for H3.6M,
  Li et al.'s CSS draw for CMU); ``RandomState(1234567890)`` re-created per action.
- ``win256``: the same draw continued to 256 windows (the first 8 are ``srnn8``), to show
  how noisy eight windows are.
- ``all``: every admissible start, stride 1.
- ``val`` and ``train``: not test protocols. Windows of the training sequences held out for
  validation (``load(holdout=True)``), or of those a run trained on (how well it fits them),
  up to ``SPLIT_WINDOWS`` per action at evenly spaced starts: no random draw, so every
  choice is scored on the same windows.

A window is 50 observed frames (49 "encoder" frames and the last observed frame at index
49) followed by ``t_out`` target frames.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skelrepro.data.dataset import MotionData
from skelrepro.data.io import DataError
from skelrepro.data.specs import SeqId

SOURCE_LEN = 50  # observed frames per window (index 49 = the seed / last observed frame)
SRNN_SEED = 1234567890
PROTOCOLS = {"srnn8": 8, "win256": 256, "all": None}
VALIDATION, TRAINING = "val", "train"  # also the MotionData attributes they read
SPLIT_WINDOWS = 64


@dataclass(frozen=True)
class Windows:
    """Which windows of which test sequences one action is evaluated on."""

    protocol: str
    action: str
    t_out: int
    seqs: tuple[SeqId, ...]
    starts: np.ndarray  # (W,) start frame of each window in its 25 fps sequence

    @property
    def split(self) -> str:
        """Which of MotionData's sequence dicts the windows come from."""
        return self.protocol if self.protocol in (VALIDATION, TRAINING) else "test"

    def __len__(self) -> int:
        return len(self.starts)


def srnn_starts(lengths: list[int], n: int, low: int, span: int) -> tuple[list[int], np.ndarray]:
    """Draw ``n`` starts alternating over the test sequences, numpy legacy ``randint``.

    Returns (which sequence each window uses, start). Legacy RandomState semantics matter:
    the rejection sampling depends on the range, so torch or Generator would differ.
    """
    rng = np.random.RandomState(SRNN_SEED)
    which = [i % len(lengths) for i in range(n)]
    starts = np.array([rng.randint(low, lengths[w] - span) for w in which], dtype=np.int64)
    return which, starts


def test_windows(data: MotionData, action: str, protocol: str, t_out: int,
                 span: int | None = None) -> Windows:
    """The named test windows of ``action`` for horizon ``t_out`` (10 or 25 frames).

    ``span`` overrides the frames a draw reserves after its start: 150 for H3.6M, 50 + t_out
    for CMU by default; ``span=75`` gives CMU short-term windows drawn like the long-term
    ones (docs/deviations.md, CMU short-term test windows).
    """
    if protocol not in PROTOCOLS:
        raise DataError(f"unknown protocol {protocol!r}; known: {', '.join(PROTOCOLS)}")
    spec = data.spec
    seqs = [s for s in spec.test_ids(action)]
    absent = [s for s in seqs if s not in data.test]
    if absent:
        raise DataError(f"{spec.title} '{action}': test sequence(s) {absent} not loaded")
    lengths = [len(data.test[s]) for s in seqs]
    if span is None:
        span = spec.test_span(t_out)
    if span < SOURCE_LEN + t_out:
        raise DataError(f"span {span} is shorter than a window ({SOURCE_LEN + t_out} frames)")
    low = spec.test_start_low
    for seq, n in zip(seqs, lengths):
        if n - span <= low:
            raise DataError(f"{spec.title} {seq}: only {n} frames, too short for {span}-frame windows")
    n = PROTOCOLS[protocol]
    if n is None:
        pairs = [(i, s) for i, length in enumerate(lengths) for s in range(low, length - span)]
        which = [p[0] for p in pairs]
        starts = np.array([p[1] for p in pairs], dtype=np.int64)
    else:
        which, starts = srnn_starts(lengths, n, low, span)
    return Windows(protocol, action, t_out, tuple(seqs[w] for w in which), starts)


def split_windows(data: MotionData, action: str, t_out: int, split: str = VALIDATION,
                  n: int = SPLIT_WINDOWS) -> Windows:
    """Up to ``n`` windows of ``action``'s held-out (``val``) or training (``train``)
    sequences, starts evenly spaced over every start the training sampler could draw
    (``[low, length - (50 + t_out))``)."""
    source = getattr(data, split)
    seqs = [s for s in source if s[1] == action]
    if not seqs:
        raise DataError(f"{data.spec.title} '{action}': no {split} sequence"
                        + (" (load the data with holdout=True)" if split == VALIDATION else ""))
    length = SOURCE_LEN + t_out
    low = data.spec.train_start_low
    pairs = [(s, v) for s in seqs for v in range(low, len(source[s]) - length)]
    if not pairs:
        raise DataError(f"{data.spec.title} '{action}': {split} sequence(s) {seqs} are shorter "
                        f"than one {length}-frame window")
    picks = np.unique(np.linspace(0, len(pairs) - 1, min(n, len(pairs))).round().astype(int))
    return Windows(split, action, t_out, tuple(pairs[i][0] for i in picks),
                   np.array([pairs[i][1] for i in picks], dtype=np.int64))


def windows_for(data: MotionData, action: str, protocol: str, t_out: int,
                span: int | None = None) -> Windows:
    """The windows a protocol name stands for: a test protocol, ``val`` or ``train``."""
    if protocol in (VALIDATION, TRAINING):
        return split_windows(data, action, t_out, protocol)
    return test_windows(data, action, protocol, t_out, span)


def window_frames(data: MotionData, windows: Windows) -> np.ndarray:
    """Raw frames of every window: (W, 50 + t_out, n_cols)."""
    length = SOURCE_LEN + windows.t_out
    source = getattr(data, windows.split)
    return np.stack([source[s][v : v + length] for s, v in zip(windows.seqs, windows.starts)])
