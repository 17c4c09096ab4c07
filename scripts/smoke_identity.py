"""Do the smoke tables come out byte-identical? A refactor must not move a number.

    python scripts/smoke_identity.py            # regenerate (temporary cache) and compare
    python scripts/smoke_identity.py --record   # regenerate and write the hashes as the new reference

Regenerates the smoke profile into a temporary folder with a temporary run cache, then
compares the SHA-256 of every table CSV with ``scripts/smoke_tables.sha256``. Exits 1 and
names each table that differs, is missing or is new. Takes the smoke profile's time
(about 6 minutes on 2 idle cores).
"""
from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REFERENCE = Path(__file__).with_name("smoke_tables.sha256")


def table_hashes(tables: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(tables.glob("*.csv"))}


def read_reference(path: Path) -> dict[str, str]:
    return {name: digest for digest, name in (line.split() for line in path.read_text().splitlines() if line)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--record", action="store_true", help="write the hashes as the new reference")
    parser.add_argument("--out", help="compare an existing smoke output folder instead of regenerating")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp) / "smoke"
        if not args.out:
            env = {**os.environ, "SKELREPRO_CACHE": str(Path(tmp) / "cache")}
            subprocess.run([sys.executable, "-m", "skelrepro.reproduce", "--profile", "smoke",
                            "--out", str(out)], cwd=REPO, env=env, check=True)
        got = table_hashes(out / "tables")
    if args.record:
        REFERENCE.write_text("".join(f"{d}  {n}\n" for n, d in got.items()))
        print(f"recorded {len(got)} tables in {REFERENCE.relative_to(REPO)}")
        return 0
    want = read_reference(REFERENCE)
    bad = [f"{n}: differs" for n in want if n in got and got[n] != want[n]]
    bad += [f"{n}: missing" for n in want if n not in got]
    bad += [f"{n}: new (not in the reference)" for n in got if n not in want]
    for line in bad:
        print(line)
    print(f"{len(want) - len([b for b in bad if not b.endswith('reference)')])} of {len(want)} "
          "smoke tables byte-identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
