"""Identity of a data folder: its MANIFEST.tsv (path, git blob SHA-1, bytes, lines).

Provenance records the manifest's hash, so a table says exactly which files produced it,
and the data check verifies each present file against its manifest row.
"""
from __future__ import annotations

import gzip
import hashlib
from pathlib import Path

MANIFEST = "MANIFEST.tsv"


def git_blob_sha1(data: bytes) -> str:
    """``git hash-object`` of the (decompressed) bytes."""
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def read_manifest(root: Path) -> dict[str, dict[str, str]]:
    """path -> row for every file listed in ``root/MANIFEST.tsv`` ({} if there is none)."""
    path = Path(root) / MANIFEST
    if not path.is_file():
        return {}
    lines = path.read_text().strip().splitlines()
    header = lines[0].split("\t")
    return {row[0]: dict(zip(header, row)) for row in (l.split("\t") for l in lines[1:])}


def data_id(root: str | Path) -> str:
    """A short stable name for the data: the manifest's hash, else a listing of the files."""
    root = Path(root)
    manifest = root / MANIFEST
    if manifest.is_file():
        return "manifest-" + hashlib.sha256(manifest.read_bytes()).hexdigest()[:16]
    listing = sorted(
        f"{p.relative_to(root)}\t{p.stat().st_size}"
        for p in root.rglob("*") if p.is_file() and ".txt" in p.name
    )
    return "files-" + hashlib.sha256("\n".join(listing).encode()).hexdigest()[:16]


def verify_file(path: Path, row: dict[str, str]) -> str | None:
    """None if ``path`` matches its manifest row, else what differs."""
    raw = path.read_bytes()
    if path.suffix == ".gz":
        raw = gzip.decompress(raw)
    if "bytes_uncompressed" in row and len(raw) != int(row["bytes_uncompressed"]):
        return f"{len(raw)} bytes, manifest says {row['bytes_uncompressed']}"
    if "git_blob_sha1" in row and git_blob_sha1(raw) != row["git_blob_sha1"]:
        return "checksum differs from the manifest"
    return None
