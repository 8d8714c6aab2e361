"""The adaptive study: stage F (adaptive anti-aliasing) on the office, in four steps.

Each step is a module here; STEPS runs them in this order, each later one reading the runs
that `runs` left in bench/out/adaptive_<size>/:

  runs       the workflow at each size: F at each threshold against B, D and E, the
             extrapolation to the headset's size (bench/out/adaptive.csv, adaptive.png)
  cache      where D's and F's render CPU goes: rays, or the ambient values the overture
             left out
  criterion  F's criterion options replayed on D's rays, without re-rendering
  gap        where F's HDR-FLIP gap to E comes from (bench/out/adaptive_gap_<size>/)

ADAPTIVE_STEPS picks some of them (names, in any order; they run in STEPS's order), by
default all. ADAPTIVE_SIZES sets the sizes of every step picked, each step with its own
default (runs "128 256", cache and gap "256", criterion its first size, "128"); the other
ADAPTIVE_* variables are the steps' own (each module's docstring).

    ADAPTIVE_STEPS="cache gap" ADAPTIVE_SIZES=256 .venv/bin/python bench/run.py adaptive
"""
from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # radpano

from . import cache, criterion, gap, runs  # noqa: E402

STEPS: list[tuple[str, Callable[[], None]]] = [
    ("runs", runs.main),
    ("cache", cache.main),
    ("criterion", criterion.main),
    ("gap", gap.main),
]


def main() -> None:
    names = [n for n, _ in STEPS]
    picked = os.environ.get("ADAPTIVE_STEPS", " ".join(names)).split()
    unknown = [p for p in picked if p not in names]
    if unknown:
        raise SystemExit(f"ADAPTIVE_STEPS: no step {' '.join(unknown)} (the steps: "
                         f"{' '.join(names)})")
    for name, step in STEPS:
        if name in picked:
            print(f"-- adaptive: {name}", flush=True)
            step()
