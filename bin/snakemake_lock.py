#!/usr/bin/env python3
"""Snakemake's lock on a work directory, after a crash: remove it when stale, never when live.

    python bin/snakemake_lock.py [WORKDIR]      (exit 0: no lock or removed; 1: kept)

What is kept and why: radpano.snakemake_lock's docstring (printed by --help).
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import snakemake_lock as sl  # noqa: E402


def main(argv: list[str]) -> int:
    if any(a in ("-h", "--help") for a in argv):
        print(sl.__doc__.strip())
        return 0
    workdir = Path(argv[0]) if argv else Path.cwd()
    kept, msg = sl.clear_stale_lock(workdir)
    print(msg or f"{sl.PREFIX} {workdir.resolve()} is not locked", file=sys.stderr)
    return 1 if kept else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
