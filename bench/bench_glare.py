"""Glare from the panorama against glare from a direct render (docs/BENCHMARKS.md "Glare
by gaze direction"): for a finished run's gaze directions (glare.csv), the same eye's
180° angular fisheye rendered directly with rtrace at the run's own plan options (from
the eye's origin for that gaze, through the octree with its suns and lamps in view,
3 x 3 rays a pixel averaged: one ray a pixel would miss a source smaller than a pixel)
and evaluated by the same evalglare, beside what the workflow extracted (eq2fish of the
glare stage, evalglare): DGP, Ev (each against rtrace -I at the eye, which samples no
picture), the glare sources, and the time of each way.

    python bench/bench_glare.py RESULTS_DIR [--azimuths 0 90 180] [--eye left]

RESULTS_DIR is a run's results/<scene>[/<folder>]; its scene/calibrated_visible.oct is
made with snakemake first if missing (the bench prints the command).
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import numpy as np  # noqa: E402

from radpano import glare, poles, radenv  # noqa: E402
from radpano.footprint import eye_origin  # noqa: E402
from radpano.plan import plan_options  # noqa: E402


def gaze_ray(run: Path, eye: str, az: float, el: float, cfg: dict, vp
             ) -> tuple[np.ndarray, np.ndarray, list[str], Path]:
    """The eye's origin for that gaze (eqrays' geometry, footprint.eye_origin), the gaze
    direction, the run's plan options (its photon map, if planned) and its work directory
    (the folder holding results/: the octree names its luminaires' data files relative to
    it)."""
    d = np.array(glare.direction(az, el))
    view = cfg["view"]
    o = eye_origin(math.radians(az), math.radians(el), d, vp, view["ipd"], view["ex"],
                   view["ez"], eye, poles.pole_range(view))
    plan = json.loads((run / "plan.json").read_text())
    pmap = run / "pmap/calibrated.gpm" if plan["lighting"]["method"] == "photon_map" else None
    workdir = next(p.parent for p in run.parents if p.name == "results")
    return o, d, plan_options(run / "plan.json", pmap), workdir


def direct(run: Path, eye: str, az: float, el: float, size: int, cfg: dict, vp, env,
           options: list[str]) -> tuple[dict, float, Path]:
    """The directly rendered fisheye's evalglare row and the render's wall time."""
    o, d, opts, workdir = gaze_ray(run, eye, az, el, cfg, vp)
    vw = (f"-vta -vp {o[0]:.6f} {o[1]:.6f} {o[2]:.6f} -vd {d[0]:.6f} {d[1]:.6f} {d[2]:.6f} "
          "-vu 0 0 1 -vh 180 -vv 180")
    tmp = Path(tempfile.mkdtemp())
    big, fish = tmp / "big.hdr", tmp / f"direct_{eye}_{az:g}.hdr"
    t = time.time()
    cmd = (f"vwrays -ff {vw} -x {3 * size} -y {3 * size} | rtrace -ff -ffc "
           f"$(vwrays -d {vw} -x {3 * size} -y {3 * size}) -h+ {' '.join(opts)} "
           f"{run / 'scene/calibrated_visible.oct'} > {big}")
    p = subprocess.run(cmd, shell=True, env=env, capture_output=True, text=True, cwd=workdir)
    if p.returncode != 0:
        sys.exit(f"direct render failed: {p.stderr[-500:]}")
    q = subprocess.run(f"pfilt -1 -x /3 -y /3 {big} | getinfo -a 'VIEW= {vw}' > {fish}",
                       shell=True, env=env, capture_output=True, text=True)
    if q.returncode != 0:
        sys.exit(f"pfilt failed: {q.stderr[-300:]}")
    seconds = time.time() - t
    r = subprocess.run(["evalglare", "-d", *options, str(fish)], capture_output=True,
                       text=True, env=env, check=True)
    return glare.parse_evalglare(r.stdout), seconds, fish


def rtrace_ev(run: Path, eye: str, az: float, el: float, cfg: dict, vp, env) -> float:
    """rtrace -I (lx) at the eye's origin for that gaze, facing it, at the plan's options:
    the vertical illuminance neither picture samples (a sun is a source it tests)."""
    o, d, opts, workdir = gaze_ray(run, eye, az, el, cfg, vp)
    out = subprocess.run(["rtrace", "-h", "-I", *opts, str(run / "scene/calibrated.oct")],
                         input=" ".join(f"{x:.6f}" for x in (*o, *d)) + "\n",
                         capture_output=True, text=True, env=env, check=True, cwd=workdir)
    return float(out.stdout.split()[0]) * 179


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--azimuths", type=float, nargs="+", default=[0.0, 90.0, 180.0])
    ap.add_argument("--eye", default="left")
    a = ap.parse_args()
    run = a.run.resolve()
    env = radenv.radiance_env("auto")
    if not (run / "scene/calibrated_visible.oct").is_file():
        sys.exit(f"make {run / 'scene/calibrated_visible.oct'} first (snakemake <that path> "
                 "with the run's config)")
    prov = json.loads((run / "provenance.json").read_text())
    cfg = prov["config"]
    rows = {(r["eye"], r["azimuth_deg"], r["elevation_deg"]): r
            for r in glare.read_table(run / "glare.csv")}
    doc = json.loads((run / "glare.json").read_text())
    size, stage = int(doc["fisheye"]), doc["stage"]
    vp, forward = doc["viewpoint"], float(doc["forward_deg"])
    print(f"{run}: stage {stage}, fisheye {size}², eye {a.eye}")
    print("| gaze azimuth | DGP extracted | DGP direct | Ev extracted (lx) | Ev direct (lx) | "
          "Ev rtrace -I (lx) | sources extracted / direct | time extracted | time direct |")
    print("|---|---|---|---|---|---|---|---|---|")
    for az in a.azimuths:
        t = time.time()
        ext = glare.evaluate(run / f"{stage}.hdr", a.eye, az, 0.0, forward, size,
                             ROOT / "build/bin", env, vp)
        t_ext = time.time() - t
        dres, t_dir, _fish = direct(run, a.eye, az, 0.0, size, cfg, vp, env, [])
        m = dres["metrics"]
        ref = rows.get((a.eye, az, 0.0))
        if ref is not None and abs(ref["dgp"] - ext["dgp"]) > 1e-4:
            print(f"  (glare.csv's DGP {ref['dgp']:.4f} differs from this extraction's)")
        ev = rtrace_ev(run, a.eye, az, 0.0, cfg, vp, env)
        print(f"| {az:g} | {ext['dgp']:.3f} | {m['dgp']:.3f} | {ext['ev_lx']:.4g} "
              f"({ext['ev_lx'] / ev - 1:+.1%}) | {m['E_v']:.4g} ({m['E_v'] / ev - 1:+.1%}) | "
              f"{ev:.4g} | {ext['sources']} / {len(dres['sources'])} | {t_ext:.1f} s | "
              f"{t_dir:.1f} s |")


if __name__ == "__main__":
    main()
