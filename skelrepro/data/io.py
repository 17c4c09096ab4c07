"""Reading one motion file (``.txt`` or ``.txt.gz``) with strict validation.

Every failure raises :class:`DataError` naming the file and what is wrong with it, so a
user with a half-downloaded dataset learns which file to fetch again.
"""
from __future__ import annotations

import gzip
import io
import zlib
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

GZIP_MAGIC = b"\x1f\x8b"


class DataError(ValueError):
    """A data file or folder is missing, malformed or not what the protocol needs."""


def find_motion_file(stem: Path) -> Path | None:
    """Return ``stem.txt`` or ``stem.txt.gz`` (plain text preferred), or None if neither exists.

    Both present is fine when they hold the same text (a gunzipped copy beside the
    original); if they differ, which one is "the" sequence is ambiguous: DataError.
    """
    found = [p for p in (stem.with_name(stem.name + s) for s in (".txt", ".txt.gz")) if p.is_file()]
    if len(found) == 2 and not _same_text(*found, *(p.stat().st_mtime_ns for p in found)):
        raise DataError(f"{found[0]} and {found[1]}: two files for one sequence with different "
                        "contents; delete the wrong one")
    return found[0] if found else None


@lru_cache(maxsize=64)
def _same_text(plain: Path, packed: Path, _m1: int, _m2: int) -> bool:
    return _read_text(plain).strip() == _read_text(packed).strip()


def _read_text(path: Path) -> str:
    if not path.exists():
        raise DataError(f"{path}: file not found")
    if not path.is_file():
        raise DataError(f"{path}: not a regular file")
    raw = path.read_bytes()
    if path.suffix == ".gz":
        if not raw.startswith(GZIP_MAGIC):
            raise DataError(f"{path}: not a gzip file (bad magic bytes)")
        try:
            raw = gzip.decompress(raw)
        except (EOFError, OSError, zlib.error) as exc:
            raise DataError(f"{path}: truncated or corrupt gzip stream ({exc})") from None
    try:
        return raw.decode("ascii")
    except UnicodeDecodeError as exc:
        raise DataError(f"{path}: not a text file of numbers (byte {exc.start} is not ASCII)") from None


def _diagnose(path: Path, lines: list[str], n_cols: int) -> DataError:
    """Find the first bad line; only called when the fast parser already failed."""
    for number, line in enumerate(lines, start=1):
        fields = line.split(",")
        if len(fields) != n_cols:
            hint = " (truncated file?)" if number == len(lines) else ""
            return DataError(
                f"{path}: line {number} has {len(fields)} values, expected {n_cols}{hint}"
            )
        try:
            values = [float(f) for f in fields]
        except ValueError:
            bad = next(f for f in fields if not _is_float(f))
            return DataError(f"{path}: line {number}: unparsable value {bad!r}")
        if not np.all(np.isfinite(values)):
            return DataError(f"{path}: line {number} contains NaN or inf")
    return DataError(f"{path}: could not be parsed as {n_cols} comma-separated floats")


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_motion_file(path: str | Path, n_cols: int) -> np.ndarray:
    """Read a motion file: one frame per line, ``n_cols`` comma-separated floats.

    Returns a float64 array of shape (frames, n_cols). Raises DataError for a missing,
    empty, truncated, non-gzip, non-numeric, ragged or non-finite file.
    """
    path = Path(path)
    return _read_cached(path, path.stat().st_mtime_ns if path.exists() else -1, n_cols).copy()


@lru_cache(maxsize=512)
def _read_cached(path: Path, _mtime: int, n_cols: int) -> np.ndarray:
    text = _read_text(path)
    lines = text.strip().splitlines()
    if not lines:
        raise DataError(f"{path}: empty file")
    try:
        frame = pd.read_csv(io.StringIO(text), header=None, dtype=np.float64, engine="c")
    except (ValueError, pd.errors.ParserError):
        raise _diagnose(path, lines, n_cols) from None
    data = frame.to_numpy()
    if data.shape != (len(lines), n_cols) or not np.all(np.isfinite(data)):
        raise _diagnose(path, lines, n_cols)
    _check_range(path, data)
    data.setflags(write=False)
    return data


MAX_EXPMAP = 2 * np.pi  # canonical exp-maps stay within [-pi, pi]; 2 pi leaves slack
MAX_TRANSLATION = 1e5  # root translation (the real files stay within +-60)


def _check_range(path: Path, data: np.ndarray) -> None:
    """Values no motion file of these datasets can hold (a wrong file, or wrong columns)."""
    for cols, bound, what in ((slice(0, 3), MAX_TRANSLATION, "root translation"),
                              (slice(3, None), MAX_EXPMAP, "exponential-map")):
        part = np.abs(data[:, cols])
        if part.size and part.max() > bound:
            row, col = np.unravel_index(part.argmax(), part.shape)
            col += cols.start
            raise DataError(f"{path}: line {row + 1}, column {col + 1}: {what} value "
                            f"{data[row, col]:g} is outside +-{bound:g}, which no file of this "
                            "dataset holds (a different format?)")
