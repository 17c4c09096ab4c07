"""``python -m skelrepro data check PATH``: is this data folder usable, and for what?

Every expected file is read and validated (and checked against MANIFEST.tsv when there is
one). Missing files are reported with what they make non-evaluable, and are not an error:
real copies are often incomplete. A corrupt file or a wrong path is an error.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skelrepro.data.dataset import STD_EPS
from skelrepro.data.io import DataError, find_motion_file, read_motion_file
from skelrepro.data.manifest import read_manifest, verify_file
from skelrepro.data.specs import DATASETS, DatasetSpec, SeqId


@dataclass
class ActionStatus:
    action: str
    test_ok: bool
    n_train: int
    n_train_expected: int
    missing: list[str] = field(default_factory=list)
    reason: str = ""  # why an action with all its test files still cannot be evaluated

    @property
    def evaluable(self) -> bool:
        """The exact test protocol can run (every test file present, valid, long enough)."""
        return self.test_ok and not self.reason

    @property
    def trainable(self) -> bool:
        return self.n_train > 0


@dataclass
class DatasetReport:
    spec: DatasetSpec
    folder: Path | None
    actions: list[ActionStatus] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    @property
    def evaluable(self) -> list[str]:
        return [a.action for a in self.actions if a.evaluable]


Moments = tuple[int, np.ndarray, np.ndarray]  # frames, per-dim mean, per-dim sum of squared deviations


def _status(spec: DatasetSpec, folder: Path, seq: SeqId, manifest: dict, root: Path):
    """('ok' | 'missing' | an error message, name, frames at 25 fps, the full-rate file's
    moments) for one sequence file."""
    stem = spec.stem(folder, seq)
    name = str(stem.relative_to(folder))
    try:
        path = find_motion_file(stem)
        if path is None:
            return "missing", name, 0, None
        data = read_motion_file(path, spec.n_cols)
    except DataError as exc:
        return str(exc), name, 0, None
    rel = str(path.relative_to(root)).removesuffix(".gz")
    row = manifest.get(rel)
    if row is not None:
        problem = verify_file(path, row)
        if problem:
            return f"{path}: {problem}", name, 0, None
    mean = data.mean(axis=0)
    moments = (len(data), mean, ((data - mean) ** 2).sum(axis=0))
    return "ok", name, (len(data) + 1) // 2, moments  # frames at the protocol's 25 fps


def _pooled_std(parts: list[Moments]) -> np.ndarray:
    """The per-dim std (ddof 0) of the files' frames concatenated, from their moments."""
    n, mean, m2 = parts[0]
    for k, mu, q in parts[1:]:
        delta = mu - mean
        total = n + k
        mean = mean + delta * k / total
        m2 = m2 + q + delta ** 2 * n * k / total
        n = total
    return np.sqrt(m2 / n)


def _varying_dims(spec: DatasetSpec, folder: Path, train: dict[str, list[Moments]]) -> list[str]:
    """The check loading makes (dataset.load): exactly the standard dims vary in the training
    files of every statistics set a run can take: each action's own and every action's
    pooled, with and without the first training file held out for validation."""
    sets = {f"{action}{' (first file held out)' if held else ''}": parts[held:]
            for action, parts in train.items() for held in (0, 1)}
    every = [p for parts in train.values() for p in parts]
    held_out = [p for parts in train.values() for p in parts[1:]]
    sets.update({"every action (pooled)": every, "every action (pooled, first files held out)": held_out})
    errors = []
    for label, parts in sets.items():
        if not parts:
            continue
        used = tuple(np.flatnonzero(_pooled_std(parts) >= STD_EPS))
        if used != spec.used_dims:
            errors.append(f"{folder}: {len(used)} dims vary in the training data of {label}, the "
                          f"standard {spec.title} protocol uses {len(spec.used_dims)}; the files are "
                          "not the standard release")
    return errors


def _too_short(spec: DatasetSpec, test: list[tuple[str, str, int]]) -> str:
    need = spec.min_test_frames()
    short = [f"{name} has {n}" for status, name, n in test if status == "ok" and n < need]
    return (f"test file too short: {', '.join(short)} frames at 25 fps; the protocol's windows "
            f"need at least {need}") if short else ""


def check_dataset(spec: DatasetSpec, root: str | Path) -> DatasetReport:
    root = Path(root)
    try:
        folder = spec.locate(root)
    except DataError as exc:
        return DatasetReport(spec, None, errors=[str(exc)])
    manifest = read_manifest(root)
    report = DatasetReport(spec, folder)
    moments: dict[str, list[Moments]] = {}
    for action in spec.actions:
        train = [_status(spec, folder, s, manifest, root) for s in spec.train_ids(action)]
        test = [_status(spec, folder, s, manifest, root) for s in spec.test_ids(action)]
        for status, _, _, _ in train + test:
            if status not in ("ok", "missing"):
                report.errors.append(status)
        missing = [name for status, name, _, _ in train + test if status == "missing"]
        moments[action] = [m for status, _, _, m in train if status == "ok"]
        report.actions.append(ActionStatus(
            action,
            test_ok=all(s == "ok" for s, _, _, _ in test),
            n_train=sum(s == "ok" for s, _, _, _ in train),
            n_train_expected=len(train),
            missing=missing,
            reason=_too_short(spec, [t[:3] for t in test]),
        ))
    if not report.errors:
        report.errors += _varying_dims(spec, folder, {a: m for a, m in moments.items() if m})
    return report


def check_folder(root: str | Path) -> list[DatasetReport]:
    """Reports for every dataset layout found under ``root``; DataError if none is."""
    root = Path(root)
    if not root.exists():
        raise DataError(f"{root}: data folder not found")
    reports = [check_dataset(spec, root) for spec in DATASETS.values()]
    found = [r for r in reports if r.folder is not None]
    if not found:
        raise DataError("; ".join(e for r in reports for e in r.errors))
    return found


def evaluable_actions(spec: DatasetSpec, root: str | Path) -> list[str]:
    """Actions whose test files are all present, valid and long enough for the protocol's
    windows: the same verdict as ``data check`` (a corrupt file raises DataError naming it)."""
    root = Path(root)
    folder = spec.locate(root)
    manifest = read_manifest(root)
    out = []
    for a in spec.actions:
        test = [_status(spec, folder, s, manifest, root)[:3] for s in spec.test_ids(a)]
        errors = [status for status, _, _ in test if status not in ("ok", "missing")]
        if errors:
            raise DataError("; ".join(errors))
        if all(status == "ok" for status, _, _ in test) and not _too_short(spec, test):
            out.append(a)
    return out


def _short(names: list[str], limit: int = 4) -> str:
    return ", ".join(names) if len(names) <= limit else f"{', '.join(names[:limit])} and {len(names) - limit} more"


def trainable_actions(spec: DatasetSpec, root: str | Path) -> list[str]:
    """Actions with at least one training file (existence only)."""
    folder = spec.locate(root)
    return [a for a in spec.actions
            if any(find_motion_file(spec.stem(folder, s)) for s in spec.train_ids(a))]


def format_report(reports: list[DatasetReport], root: str | Path | None = None,
                  label: str | None = None) -> str:
    """The report as text; folders under ``root`` are shown under ``label`` (the data
    folder as the user gave it) rather than as this machine's absolute path."""
    lines = []
    for r in reports:
        shown = r.folder
        if root is not None and label is not None:
            shown = Path(label) / Path(r.folder).relative_to(Path(root))
        lines.append(f"{r.spec.title}: {Path(shown).as_posix()}")
        for a in r.actions:
            if a.n_train == 0 and not a.test_ok and len(a.missing) == a.n_train_expected + len(r.spec.test_ids(a.action)):
                lines.append(f"  {a.action:<18} absent (no file of this action)")
                continue
            verdict = ("evaluable" if a.evaluable else f"NOT evaluable ({a.reason})" if a.reason
                       else "NOT evaluable (test file missing)")
            train = f"train {a.n_train}/{a.n_train_expected}"
            note = " (pooled model only)" if a.evaluable and not a.trainable else ""
            miss = f"  missing: {_short(a.missing)}" if a.missing else ""
            lines.append(f"  {a.action:<18} {verdict:<34} {train}{note}{miss}")
        lines.append(f"  -> {len(r.evaluable)}/{len(r.actions)} actions evaluable under the exact protocol")
        for e in r.errors:
            lines.append(f"  ERROR {e}")
    return "\n".join(lines)
