#!/usr/bin/env python3
"""Colour of a light source from its correlated colour temperature, in Radiance RGB.

    python bin/cct.py 3961      prints "r g b" (unit luminance; radpano.cct says how)
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import cct  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=cct.__doc__.split("\n\n")[0])
    ap.add_argument("kelvin", type=float, help="correlated colour temperature in K (1667-25000)")
    args = ap.parse_args(argv)
    try:
        r, g, b = cct.cct_to_rgb(args.kelvin)
    except ValueError as exc:
        print(f"cct: {exc}", file=sys.stderr)
        return 1
    print(f"{r:.6f} {g:.6f} {b:.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
