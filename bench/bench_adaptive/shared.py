"""What the adaptive study's steps share: where a size's run lives, the headset's density,
the sizes asked for, which pixels F refined, and the records of a pass's samples file."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "bench" / "out"
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")
RES = "results/office"
HEADSET = 5760                      # the Quest 2's panorama side
HEADSET_PPD = HEADSET / 360.0       # its pixels per degree: 16


def run_dir(size: int) -> Path:
    """The folder the runs step runs the workflow in at `size`."""
    return OUT / f"adaptive_{size}"


def results(size: int) -> Path:
    """That run's results/office/."""
    return run_dir(size) / RES


def asked_sizes(default: str) -> list[int]:
    """ADAPTIVE_SIZES (each step has its own default)."""
    return [int(s) for s in os.environ.get("ADAPTIVE_SIZES", default).split()]


def refined(variant: Path, size: int, passes: int, f: int) -> np.ndarray:
    """size × size True where F's refinement passes listed a subpixel (of D's f-times grid)
    of the pixel."""
    mask = np.zeros((size, size), dtype=bool)
    for k in range(1, passes + 1):
        text = (variant / f"pass{k}.list").read_text().split()
        if text:
            rc = np.array(text, dtype=np.int64).reshape(-1, 2) // f
            mask[rc[:, 0], rc[:, 1]] = True
    return mask


# one record of a pass's samples (rtrace -ff -ovLNm): 7 floats (colour, distance, normal),
# then the modifier's name and a tab
RECORD_FLOATS = 7


def sample_spans(smp: Path, data: bytes) -> list[tuple[int, int]]:
    """(start, end) in `data` (the bytes of the samples file `smp`) of each record."""
    spans = []
    pos, head = 0, 4 * RECORD_FLOATS
    while pos < len(data):
        if pos + head > len(data):
            raise SystemExit(f"{smp}: record {len(spans)} truncated")
        end = data.find(b"\t", pos + head)
        if end < 0:
            raise SystemExit(f"{smp}: record {len(spans)} has no tab-ended modifier")
        spans.append((pos, end + 1))
        pos = end + 1
    return spans
