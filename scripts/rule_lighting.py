"""Rule script: luminance at the reference points and a coarse grid of directions, traced
from the viewpoint by one rtrace with one set of ambient options and a fresh ambient cache.

Rays: each reference point over a 0.5° spot (`samples` rays, as the calibration traces
it), then `grid` = [n_az, n_alt] directions from the viewpoint (azimuths 0, 360/n_az, …;
altitudes evenly between −60° and +60°, never a pole). The CPU seconds of rtrace itself
(getrusage of the children) are written beside the rule's benchmark, which samples.
"""

import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hdrio  # noqa: E402
import points as pts  # noqa: E402


def override(opts: list[str], new: dict) -> list[str]:
    """rtrace arguments with some options replaced (or added): ["-ab", "2", "-u-"] with
    {"ab": 8} -> ["-ab", "8", "-u-"]. An option is a token "-" + letter; its values are
    the tokens up to the next option (negative numbers are values)."""
    parsed: dict[str, list[str]] = {}
    key = None
    for t in opts:
        if len(t) > 1 and t[0] == "-" and t[1].isalpha():
            key = t[1:]
            parsed[key] = []
        elif key is None:
            raise ValueError(f"rtrace options: value {t!r} before any option")
        else:
            parsed[key].append(t)
    for k, v in new.items():
        switches = [s for s in parsed if s.rstrip("+-") == k and s != k]
        for s in switches:
            del parsed[s]
        if isinstance(v, bool):
            parsed.pop(k, None)
            parsed[f"{k}{'+' if v else '-'}"] = []
        else:
            parsed[k] = str(v).split()
    return [tok for k, vals in parsed.items() for tok in (f"-{k}", *vals)]


def grid_directions(n_az: int, n_alt: int) -> np.ndarray:
    az = np.arange(n_az) * 2 * math.pi / n_az
    alt = np.radians(np.linspace(-60, 60, n_alt)) if n_alt > 1 else np.zeros(1)
    a, e = np.meshgrid(az, alt)
    return np.stack([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)], -1).reshape(-1, 3)


def trace(octree: str, viewpoint, plist, samples: int, grid, opts: list[str],
          env: dict[str, str]) -> dict:
    vp = np.asarray(viewpoint, dtype=float)
    dirs = [pts.spot_directions(np.asarray(p.pos) - vp, 0.5, samples) for p in plist]
    dirs.append(grid_directions(*grid))
    d = np.vstack(dirs)
    text = "".join(f"{vp[0]:.9g} {vp[1]:.9g} {vp[2]:.9g} {x:.9g} {y:.9g} {z:.9g}\n"
                   for x, y, z in d)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    out = subprocess.run(["rtrace", "-h", "-ov", "-faa", *opts, octree], input=text,
                         env=env, capture_output=True, text=True)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"rtrace exited {out.returncode}: {out.stderr.strip()}")
    vals = np.array(out.stdout.split(), dtype=float).reshape(-1, 3)
    if len(vals) != len(d):
        raise RuntimeError(f"rtrace returned {len(vals)} values for {len(d)} rays")
    lum = hdrio.luminance(vals)
    n = len(plist) * samples
    return {"options": opts,
            "points": {p.name: float(lum[i * samples:(i + 1) * samples].mean())
                       for i, p in enumerate(plist)},
            "grid": [float(v) for v in lum[n:]],
            "grid_shape": list(grid), "rays": int(len(d)),
            "rtrace_cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "rtrace_wall_s": wall}


def run(sm) -> None:
    plist = pts.load_points(Path(sm.input.points))
    if "plan" in sm.input.keys():
        import plan as planner
        base = planner.plan_options(sm.input.plan)
    else:
        base = list(sm.params.base)
    opts = override(base, dict(sm.params.overrides))
    doc = trace(sm.input.oct, sm.params.viewpoint, plist, sm.params.samples,
                sm.params.grid, opts, dict(os.environ))
    Path(sm.output[0]).write_text(json.dumps(doc, indent=1) + "\n")
    with open(sm.log[0], "w") as log:
        print(" ".join(doc["options"]), json.dumps(doc["points"]),
              f"rtrace {doc['rtrace_cpu_s']:.2f} s CPU", file=log)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
