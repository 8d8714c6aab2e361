"""What the tests (tests/) and the benchmarks (bench/) both build on: a lit box scene, the
office's luminaires and octree, constant RLE scanlines, and the peak memory of a running
process. Nothing in the workflow uses it."""
from __future__ import annotations

import subprocess
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent

# A 4 x 3 x 3 m coloured box around the origin, a rug and one spherical lamp: enough for
# rtrace to give every ray a different, finite value (direct light only needs no -ab).
LIT_BOX_SCENE = """\
void plastic wall 0 0 5 .6 .45 .3 0 0
void plastic floor 0 0 5 .2 .3 .5 0 0
void light lamp 0 0 3 40 35 30
!genbox wall room 4 3 3 -i | xform -t -2 -1.5 -1.5
floor polygon rug 0 0 12  -1 -1 -1.49  1 -1 -1.49  1 .5 -1.49  -1 .5 -1.49
lamp sphere bulb 0 0 4 .6 -.4 1.1 .2
"""


def rle_line(w: int, comps: list[bytes]) -> bytes:
    """A new-style RLE scanline: the 2 2 W marker, then the four encoded components."""
    return bytes([2, 2, w >> 8, w & 255]) + b"".join(comps)


def rle_const_row(w: int, pixel: bytes) -> bytes:
    """One new-style RLE scanline of w equal RGBE pixels (runs of at most 127)."""
    comp = []
    for c in range(4):
        out, left = bytearray(), w
        while left:
            n = min(127, left)
            out += bytes([128 + n, pixel[c]]) if n >= 2 else bytes([1, pixel[c]])
            left -= n
        comp.append(bytes(out))
    return rle_line(w, comp)


def peak_rss_mib(pid: int) -> float | None:
    """VmHWM (peak resident set, MiB) of a running process, from /proc; None once it is
    gone. (wait4's ru_maxrss is useless from Python: a forked child inherits its size.)"""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return None


def build_office(d: Path, env: dict[str, str]) -> dict:
    """The office's two ies2rad luminaires (d/luminaires.rad) and its frozen octree
    (d/office.oct) in d; returns its scene.yaml."""
    sc = yaml.safe_load((ROOT / "scenes/office/scene.yaml").read_text())
    subprocess.run(["ies2rad", "-dm", "-t", "default", "-o", str(d / "luminaire"),
                    str(ROOT / "scenes/office/luminaire.ies")], env=env, check=True,
                   capture_output=True)
    lum = "".join(subprocess.run(["xform", "-t", *map(str, xyz), str(d / "luminaire.rad")],
                                 env=env, check=True, capture_output=True,
                                 text=True).stdout for xyz in sc["luminaire"]["positions"])
    (d / "luminaires.rad").write_text(lum)
    with open(d / "office.oct", "wb") as f:
        subprocess.run(["oconv", "-f", str(d / "luminaires.rad"), *sc["files"]],
                       cwd=ROOT / "scenes/office", env=env, check=True, stdout=f)
    return sc
