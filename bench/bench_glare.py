"""Glare from the panorama against glare from a direct render (docs/BENCHMARKS.md "Glare
by gaze direction"): for a finished run's gaze directions (glare.csv), the same eye's
180° angular fisheye rendered directly with rtrace at the run's own plan options (from
the eye's origin for that gaze, through the octree with its suns and lamps in view,
3 x 3 rays a pixel averaged, and the subpixels round a source far brighter than the
picture traced again with 32 x 32 rays each: one ray a pixel would miss a source smaller
than a pixel, nine would hold however much of it they happened to meet)
and evaluated by the same evalglare, beside what the workflow extracted (eq2fish of the
glare stage, evalglare): DGP, Ev (each against rtrace -I at the eye, which samples no
picture), the glare sources, and the time of each way. Where the run conserves suns or
small lamps, the extraction is the workflow's: the stage without them (nosun/) resampled,
their samples added at the fisheye's resolution (glare.fisheye_additions).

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

from radpano import glare, hdrio, poles, radenv, sunsplat  # noqa: E402
from radpano.footprint import eye_origin  # noqa: E402
from radpano.plan import plan_options  # noqa: E402

SUB = 3              # rays a pixel a side
REFINE_RATIO = 1e3   # a subpixel this many times the mean luminance is a source to refine
DENSE = 32           # rays a refined subpixel a side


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


def trace(vw: str, side: int, octree: Path, opts: list[str], workdir: Path, env: dict,
          positions: np.ndarray | None = None) -> np.ndarray:
    """rtrace's radiance (n x 3) for the view's rays on a side x side picture: every pixel
    centre in scanline order, or the picture positions given (x, y from the bottom left, in
    pixels, fractions allowed: vwrays -i). Run in the work directory, which the octree's
    data files are named from."""
    with tempfile.NamedTemporaryFile("w", suffix=".txt") as pos:
        if positions is None:
            src = f"vwrays -ff {vw} -x {side} -y {side}"
        else:
            np.savetxt(pos, positions, fmt="%.6f")
            pos.flush()
            src = f"vwrays -i -ff {vw} -x {side} -y {side} < {pos.name}"
        p = subprocess.run(f"{src} | rtrace -ff -h- {' '.join(opts)} {octree}", shell=True,
                           env=env, capture_output=True, cwd=workdir)
    if p.returncode != 0:
        sys.exit(f"direct render failed: {p.stderr.decode()[-500:]}")
    out = np.frombuffer(p.stdout, dtype=np.float32).astype(np.float64).reshape(-1, 3)
    expect = side * side if positions is None else len(positions)
    if len(out) != expect:
        sys.exit(f"direct render: {len(out)} rays traced, {expect} asked for")
    return out


def direct(run: Path, eye: str, az: float, el: float, size: int, cfg: dict, vp, env,
           options: list[str]) -> tuple[dict, float, Path, int]:
    """The directly rendered fisheye's evalglare row, the render's wall time, the picture
    and how many of its subpixels were refined.

    SUB x SUB rays a pixel, averaged; then every subpixel within two of one brighter than
    REFINE_RATIO x the picture's mean luminance (a source far smaller than a subpixel: a sun)
    is traced again with DENSE x DENSE rays and their mean taken, so that the source's share
    of each pixel is its area's to within the grid's edge (~1/DENSE of a subpixel), not
    however many of the 9 rays it happened to meet."""
    o, d, opts, workdir = gaze_ray(run, eye, az, el, cfg, vp)
    vw = (f"-vta -vp {o[0]:.6f} {o[1]:.6f} {o[2]:.6f} -vd {d[0]:.6f} {d[1]:.6f} {d[2]:.6f} "
          "-vu 0 0 1 -vh 180 -vv 180")
    octree = run / "scene/calibrated_visible.oct"
    side = SUB * size
    t = time.time()
    big = trace(vw, side, octree, opts, workdir, env).reshape(side, side, 3)
    lum = big @ hdrio.LUM_WEIGHTS
    hot = lum > REFINE_RATIO * lum[lum > 0].mean()
    near = np.zeros_like(hot)
    for dr in range(-2, 3):
        for dc in range(-2, 3):
            near |= np.roll(np.roll(hot, dr, 0), dc, 1)
    rows, cols = np.nonzero(near)
    if len(rows):
        f = (np.arange(DENSE) + 0.5) / DENSE
        fx, fy = np.meshgrid(f, f)
        pos = np.column_stack([(cols[:, None] + fx.ravel() - 0.5).ravel(),
                               ((side - 1 - rows)[:, None] + fy.ravel() - 0.5).ravel()])
        dense = trace(vw, side, octree, opts, workdir, env, pos)
        big[rows, cols] = dense.reshape(len(rows), DENSE * DENSE, 3).mean(axis=1)
    fish = big.reshape(size, SUB, size, SUB, 3).mean(axis=(1, 3))
    seconds = time.time() - t
    path = Path(tempfile.mkdtemp()) / f"direct_{eye}_{az:g}.hdr"
    hdrio.write_with_pvalue(path, fish, env, [f"VIEW= {vw}"])
    r = subprocess.run(["evalglare", "-d", *options, str(path)], capture_output=True,
                       text=True, env=env, check=True)
    return glare.parse_evalglare(r.stdout), seconds, path, len(rows)


def rtrace_ev(run: Path, eye: str, az: float, el: float, cfg: dict, vp, env) -> float:
    """rtrace -I (lx) at the eye's origin for that gaze, facing it, at the plan's options:
    the vertical illuminance neither picture samples (a sun is a source it tests)."""
    o, d, opts, workdir = gaze_ray(run, eye, az, el, cfg, vp)
    out = subprocess.run(["rtrace", "-h", "-I", *opts, str(run / "scene/calibrated.oct")],
                         input=" ".join(f"{x:.6f}" for x in (*o, *d)) + "\n",
                         capture_output=True, text=True, env=env, check=True, cwd=workdir)
    # the illuminance of the RGB irradiance (179 times the luminance weights): the red
    # channel alone reads a warm luminaire's light 15 % high (the office's)
    return float(hdrio.luminance(np.array([float(x) for x in out.stdout.split()[:3]])))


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
    # as rules/glare.smk does: with conserved suns or lamps, the stage without them and
    # their samples added at the fisheye's resolution
    nosun, sfile = run / "nosun" / f"{stage}.hdr", run / "suns" / "samples.json"
    pano, samples = ((nosun, sunsplat.read_samples(sfile)) if nosun.is_file() and sfile.is_file()
                     else (run / f"{stage}.hdr", None))
    print(f"{run}: stage {stage} ({pano.relative_to(run)}"
          f"{', its conserved sources added' if samples else ''}), fisheye {size}², "
          f"eye {a.eye}")
    print("| gaze azimuth | DGP extracted | DGP direct | Ev extracted (lx) | Ev direct (lx) | "
          "Ev rtrace -I (lx) | sources extracted / direct (their directions, 3° apart) | "
          "time extracted | time direct |")
    print("|---|---|---|---|---|---|---|---|---|")
    notes = []
    for az in a.azimuths:
        t = time.time()
        ext = glare.evaluate(pano, a.eye, az, 0.0, forward, size, ROOT / "build/bin", env,
                             vp, samples=samples)
        t_ext = time.time() - t
        dres, t_dir, _fish, refined = direct(run, a.eye, az, 0.0, size, cfg, vp, env, [])
        m = dres["metrics"]
        ref = rows.get((a.eye, az, 0.0))
        if ref is not None and abs(ref["dgp"] - ext["dgp"]) > 1e-4:
            notes.append(f"at {az:g}°, glare.csv's DGP {ref['dgp']:.4f} differs from this "
                         f"extraction's {ext['dgp']:.4f}")
        ev = rtrace_ev(run, a.eye, az, 0.0, cfg, vp, env)
        print(f"| {az:g} | {ext['dgp']:.3f} | {m['dgp']:.3f} | {ext['ev_lx']:.4g} "
              f"({ext['ev_lx'] / ev - 1:+.1%}) | {m['E_v']:.4g} ({m['E_v'] / ev - 1:+.1%}) | "
              f"{ev:.4g} | {ext['sources']} / {len(dres['sources'])} (directions "
              f"{len(directions(ext['source_list']))} / "
              f"{len(directions(glare.source_list(dres['sources'])))}) | {t_ext:.1f} s | "
              f"{t_dir:.1f} s ({refined} subpixels refined) |")
        for label, srcs in (("extracted", ext["source_list"]),
                            ("direct", glare.source_list(dres["sources"]))):
            for s in glare.source_rows([{"azimuth_deg": az, "elevation_deg": 0.0,
                                         "eye": a.eye, "source_list": srcs}]):
                notes.append(f"at {az:g}°, {label} source: {describe(s)}")
    for n in notes:
        print(n)


def directions(sources: list[dict], within_deg: float = 3.0) -> list[np.ndarray]:
    """The sources' distinct directions: each within within_deg of the first of its
    group (evalglare's peak extraction splits a filtered sun into its core and its halo,
    two sources at one centroid; a sharp one stays one)."""
    groups: list[np.ndarray] = []
    for s in sources:
        d = np.array(s["direction"], float)
        d /= np.linalg.norm(d)
        if not any(np.degrees(np.arccos(min(1.0, float(d @ g)))) < within_deg for g in groups):
            groups.append(d)
    return groups


def describe(row: dict) -> str:
    """A glare source (a glare.source_rows row): its world azimuth and elevation, its angle
    from the gaze, luminance, solid angle and its own illuminance at the eye."""
    return (f"azimuth {row['source_azimuth_deg']:.1f}°, elevation "
            f"{row['source_elevation_deg']:.1f}° ({row['from_gaze_deg']:.1f}° from the "
            f"gaze), {row['lum_cd_m2']:.4g} cd/m², {row['omega_sr']:.3g} sr, "
            f"its Ev {row['ev_lx']:.4g} lx")

if __name__ == "__main__":
    main()
