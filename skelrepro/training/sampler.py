"""Training batches: random windows of the training sequences, from a seeded stream.
"""
from __future__ import annotations

import numpy as np
import torch

from skelrepro.data.dataset import MotionData
from skelrepro.data.io import DataError
from skelrepro.eval.protocol import SOURCE_LEN


class TrainSampler:
    """Training batches as in the reference code: sequences uniform with replacement,
    start uniform in [low, n - (source_len + t_out)), from a seeded numpy RandomState.
    ``source_len``: observed frames per window, 50 (SkelNet) unless a family's code drew
    fewer (the C-RNN's 10).

    Sequences at other row rates (``data.resampled``, speed augmentation) join the pool as
    sequences of their own; those too short for one window are left out (``skipped``).
    """

    def __init__(self, data: MotionData, action: str | None, t_out: int, seed: int,
                 source_len: int = SOURCE_LEN):
        self.ids = data.train_ids(action)
        if not self.ids:
            raise DataError(f"no training sequences for {action!r}")
        self.low = data.spec.train_start_low
        self.t_out, self.source_len = t_out, source_len
        length = source_len + t_out
        extra = {k: v for k, v in data.resampled.items() if action is None or k[0][1] == action}
        self.skipped = [k for k, v in extra.items() if len(v) - length <= self.low]
        kept = [k for k in extra if k not in self.skipped]
        self.seqs = [data.normalize(data.train[k]) for k in self.ids] + [
            data.normalize(extra[k]) for k in kept]
        self.actions = [k[1] for k in self.ids] + [k[0][1] for k in kept]
        self.rng = np.random.RandomState(seed)
        self._on: dict = {}  # device -> every sequence there, end to end, and their offsets

    def batch(self, size: int) -> np.ndarray:
        """(size, source_len + t_out, dim) normalized windows."""
        return self.labelled_batch(size)[0]

    def labelled_batch(self, size: int) -> tuple[np.ndarray, list[str]]:
        """The windows of ``batch`` and the action of each (a conditional model's label)."""
        keys, starts = self._draw(size)
        length = self.source_len + self.t_out
        out = [self.seqs[k][v : v + length] for k, v in zip(keys, starts)]
        return np.stack(out), [self.actions[k] for k in keys]

    def labelled_batch_on(self, size: int, device: str) -> tuple[torch.Tensor, list[str]]:
        """The same windows gathered on ``device`` (float64, as the numpy ones), from the
        same draws: an accelerator copies no batch from the host."""
        keys, starts = self._draw(size)
        if device not in self._on:
            flat = torch.as_tensor(np.concatenate(self.seqs), dtype=torch.float64, device=device)
            offsets = torch.as_tensor(np.cumsum([0] + [len(q) for q in self.seqs[:-1]]), device=device)
            self._on[device] = flat, offsets
        flat, offsets = self._on[device]
        first = offsets[torch.as_tensor(keys, device=device)] + torch.as_tensor(starts, device=device)
        rows = first[:, None] + torch.arange(self.source_len + self.t_out, device=device)
        return flat[rows], [self.actions[k] for k in keys]

    def _draw(self, size: int) -> tuple[np.ndarray, list[int]]:
        """A batch's sequences and start frames, drawn in the reference code's order."""
        length = self.source_len + self.t_out
        keys = self.rng.randint(0, len(self.seqs), size)
        return keys, [self.rng.randint(self.low, len(self.seqs[k]) - length) for k in keys]

    def state(self) -> dict:
        return {"rng": self.rng.get_state()}

    def load_state(self, state: dict) -> None:
        self.rng.set_state(state["rng"])
