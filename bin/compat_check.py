#!/usr/bin/env python3
"""How far `devtone -compat` is from `normtiff`: mismatching 8-bit samples over random
pictures, per picture kind and flag set (or on your own pictures).

    .venv/bin/python bin/compat_check.py [--pictures 18] [--size 64] [--xyze]
                                             [--radiance pyradiance|source] [PICTURE.hdr ...]

Random pictures are log-normal in luminance with random chroma (kinds: ordinary, dark =
mesopic, hdr = histogram with heavy clipping); given pictures are checked as they are.
Prints one line per (kind, flags): mismatching samples / samples and the largest
difference in levels. Exit status 1 when any sample differs. --radiance source compares
with the normtiff `make radiance` built (and -mes442 0, the weight its build gives the
one undefined byte, docs/DESIGN.md §C).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))                 # the radpano package
from radpano import radenv  # noqa: E402
from radpano.hdrio import to_rgbe  # noqa: E402

QUEST2 = [".708", ".292", ".170", ".797", ".131", ".046", ".3127", ".3290"]
FLAGS = {"none": [], "-h": ["-h"], "-h -s": ["-h", "-s"], "-h -c": ["-h", "-c"],
         "-l": ["-l"], "-b": ["-b"], "-p Q2": ["-p", *QUEST2],
         "-h -s -p Q2": ["-h", "-s", "-p", *QUEST2]}
KINDS = {"ordinary": dict(mu=0.0, sigma=1.5, col=0.3),
         "dark": dict(mu=-5.8, sigma=1.5, col=0.4),
         "hdr": dict(mu=0.0, sigma=3.0, col=0.3)}
# --linear: low-dynamic-range pictures (normtiff's linear mapping), each its own level and
# spread, where a linear mapping's top entry shows how normtiff's build rounds it


def linear_params(i: int) -> dict[str, float]:
    rng = np.random.default_rng(7000 + i)
    return dict(mu=float(rng.uniform(-6, 3)), sigma=float(rng.uniform(0.05, 0.4)), col=0.3)


def lognormal(seed: int, size: int, mu: float, sigma: float, col: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lum = np.exp(rng.normal(mu, sigma, (size, size)))
    return to_rgbe(lum[..., None] * np.exp(rng.normal(0, col, (size, size, 3))))


def write_flat(path: Path, px: np.ndarray, xyze: bool) -> Path:
    h, w, _ = px.shape
    fmt = "32-bit_rle_xyze" if xyze else "32-bit_rle_rgbe"
    path.write_bytes(f"#?RADIANCE\nFORMAT={fmt}\n\n-Y {h} +X {w}\n".encode()
                     + np.ascontiguousarray(px, np.uint8).tobytes())
    return path


def tone_map(cmd: list[str], src: Path, out: Path, env: dict[str, str]) -> np.ndarray:
    subprocess.run([*cmd, str(src), str(out)], env=env, check=True, capture_output=True)
    inp = oiio.ImageInput.open(str(out))
    img = np.asarray(inp.read_image("uint8"), dtype=int)
    inp.close()
    return img


MES442 = {"pyradiance": "255", "source": "0"}   # as tests/conftest.py measures it


def compare(src: Path, flags: list[str], tmp: Path, env: dict[str, str],
            mes442: str) -> tuple[int, int, int]:
    ours = tone_map([str(ROOT / "build/bin/devtone"), "-compat", "-mes442", mes442, *flags],
                    src, tmp / "d.tif", env)
    theirs = tone_map(["normtiff", *flags], src, tmp / "n.tif", env)
    diff = np.abs(ours - theirs)
    return int((diff > 0).sum()), diff.size, int(diff.max())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pictures", type=int, default=18, help="random pictures per kind")
    ap.add_argument("--size", type=int, default=64, help="side of a random picture")
    ap.add_argument("--xyze", action="store_true", help="write the random pictures as XYZE")
    ap.add_argument("--linear", type=int, default=0, metavar="N",
                    help="N low-dynamic-range pictures (9 x 13, linear mappings) as well")
    ap.add_argument("--radiance", choices=sorted(MES442), default="pyradiance",
                    help="whose normtiff: the pinned wheel's or make radiance's")
    ap.add_argument("files", nargs="*", type=Path, help="check these pictures instead")
    a = ap.parse_args()
    try:
        env = radenv.radiance_env(a.radiance)
    except radenv.RadianceNotFound as exc:
        print(f"compat_check: {exc}", file=sys.stderr)
        return 2
    bad = False
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if a.files:
            sources = {str(f): [f] for f in a.files}
        else:
            sources = {kind: [write_flat(tmp / f"{kind}{i}.hdr",
                                         lognormal(100 + i, a.size, **kw), a.xyze)
                              for i in range(a.pictures)] for kind, kw in KINDS.items()}
            if a.linear:
                sources["linear"] = [write_flat(tmp / f"linear{i}.hdr", lognormal(
                    200 + i, 13, **linear_params(i))[:9], a.xyze) for i in range(a.linear)]
        for kind, files in sources.items():
            for name, flags in FLAGS.items():
                n = size = worst = 0
                for f in files:
                    dn, ds, dw = compare(f, flags, tmp, env, MES442[a.radiance])
                    n, size, worst = n + dn, size + ds, max(worst, dw)
                bad |= n > 0
                print(f"{kind:10s} {name:14s} {n:7d} / {size:8d} samples differ, "
                      f"at most {worst} levels")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
