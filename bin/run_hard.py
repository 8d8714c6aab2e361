#!/usr/bin/env python3
"""The hard-case scenes (scenes/hard/*/) through the whole workflow at a small size, and
every artifact checked.

    python bin/run_hard.py [--scenes sun_window black_room ...] [--workdir DIR]
                               [--keep] [--cores 2]

Each scene runs `snakemake all` in its own scratch work directory with the tiny test
config (32 x 32, a quick rtrace, calibration off: the scenes' points are placeholders,
so the RMSE limits are lifted), then:

  pictures   every .hdr the run left (stages A-E, the renders) reads completely with
             radpano's reader and has finite, non-negative pixels; the EXR likewise;
  tone map   the TIFF (and PNG) open, have the panorama's size, and are monotonic in the
             stage-E luminance: a pixel darker than another by more than 10 % is never
             brighter on the display by more than 16 levels, among pixels of about the
             same chromaticity (a NaN or an overflow in the mapping breaks that);
  poles      eqrays' default-mode rays for every render of the run (its size, jitter and
             seed): the first row of each eye looks above the horizon, the last below it;
             for poles_seam, the zenith lamp stays in the first rows of both eyes of
             stage B (jittered) and never shows in their last rows;
  seam       for poles_seam, the filtered stages' left and right edges join no worse than
             their neighbouring columns do (gaussfilt -wrap).

Exit status 0 when every scene passes; a table of the checks is printed either way.
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))                 # the radpano package
from radpano import hdrio, radenv, sunsplat  # noqa: E402

SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")
BIN = ROOT / "build" / "bin"

CONFIG = {
    "output": {"width": 32, "height": 32},
    "rtrace": {"ab": 1, "aa": 0.25, "ar": 32, "ad": 128, "as": 64, "lr": 6, "lw": 0.01},
    "calibration": {"enabled": False, "samples": 1},
    "validation": {"max_rmse": 1e12, "stage_spread": 100.0},
}


class Report:
    def __init__(self, scene: str):
        self.scene = scene
        self.rows: list[tuple[str, bool, str]] = []

    def check(self, name: str, ok: bool, detail: str = "") -> bool:
        self.rows.append((name, bool(ok), detail))
        return bool(ok)

    @property
    def passed(self) -> bool:
        return all(ok for _, ok, _ in self.rows)


def run_scene(scene: str, wd: Path, cores: int) -> subprocess.CompletedProcess:
    wd.mkdir(parents=True, exist_ok=True)
    cfg = dict(CONFIG, scene=f"hard/{scene}")
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    cmd = [SNAKEMAKE, "all", "-s", str(ROOT / "Snakefile"), "-d", str(wd), "--cores",
           str(cores), "--configfile", str(wd / "config.yaml")]
    return subprocess.run(cmd, capture_output=True, text=True)


def picture_ok(path: Path, env, rep: Report) -> np.ndarray | None:
    info = subprocess.run([str(BIN / "rgbecat"), "-i", str(path)], capture_output=True,
                          text=True)
    if not rep.check(f"{path.name} reads", info.returncode == 0, info.stderr.strip()):
        return None
    px = hdrio.read_with_pvalue(path, env)
    finite = np.isfinite(px).all()
    nonneg = (px >= 0).all() if finite else False
    lum = hdrio.luminance(px) if finite else px
    rep.check(f"{path.name} finite, >= 0", finite and nonneg,
              f"luminance {np.nanmin(lum):.3g} .. {np.nanmax(lum):.3g} cd/m2")
    return px


def first_last_rows(w: int, h: int, jitter: float, seed: int, vp, view) -> tuple[bool, str]:
    """eqrays' default mode at this size: each eye's first row up, last row down."""
    bad = []
    for y0 in (0, h // 2 - 1, h // 2, h - 1):
        cmd = [str(BIN / "eqrays"), "-x", str(w), "-y", str(h), "-vp", *map(str, vp),
               "-ipd", str(view["ipd"]), "-ex", str(view["ex"]), "-ez", str(view["ez"]),
               "-rows", str(y0), str(y0 + 1), "-fd"]
        if jitter:
            cmd += ["-j", str(jitter), "-seed", str(seed)]
        rays = np.frombuffer(subprocess.run(cmd, capture_output=True, check=True).stdout,
                             np.float64).reshape(-1, 6)
        up = y0 in (0, h // 2)
        z = rays[:, 5]
        if (up and z.min() <= 0) or (not up and z.max() >= 0):
            bad.append(f"row {y0}: z in [{z.min():.3g}, {z.max():.3g}]")
    return not bad, "; ".join(bad) or f"{w}x{h} j {jitter}"


def tiff_monotonic(tif: Path, e_rgb: np.ndarray, rep: Report) -> None:
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(tif))
    if not rep.check(f"{tif.name} opens", not buf.has_error, buf.geterror()):
        return
    img = buf.get_pixels(oiio.FLOAT)
    e_lum = hdrio.luminance(e_rgb)
    h, w = e_lum.shape
    rep.check(f"{tif.name} size", img.shape[:2] == (h, w), f"{img.shape} vs {(h, w)}")
    if img.shape[:2] != (h, w):
        return
    y = (img[..., :3] * 255) @ np.array([0.2126, 0.7152, 0.0722]) if img.shape[2] >= 3 \
        else img[..., 0] * 255
    # colour makes display luma non-monotonic in luminance across hues (gamut change,
    # per-channel clipping): compare pixels of about the same chromaticity (bins of 0.02
    # in r and g of r g b / (r + g + b)), each bin on its own
    tot = e_rgb.sum(axis=-1)
    ok_px = tot > 0
    chroma = np.where(ok_px[..., None], e_rgb / np.where(ok_px, tot, 1)[..., None], 0)
    key = np.floor(chroma[..., 0] / 0.02) * 100 + np.floor(chroma[..., 1] / 0.02)
    worst, detail, compared = 0.0, "", 0
    for k in np.unique(key[ok_px]):
        sel = ok_px & (key == k)
        if sel.sum() < 2:
            continue
        compared += int(sel.sum())
        order = np.argsort(e_lum[sel], kind="stable")
        lum, disp = e_lum[sel][order], y[sel][order]
        j, run_max = 0, -np.inf   # the brightest display among pixels >= 10 % darker
        for i in range(len(lum)):
            while j < i and lum[j] < 0.9 * lum[i]:
                run_max = max(run_max, disp[j])
                j += 1
            if run_max - disp[i] > worst:
                worst = run_max - disp[i]
                detail = f"L {lum[i]:.3g} shows {disp[i]:.0f}, a darker pixel {run_max:.0f}"
    rep.check(f"{tif.name} monotonic in luminance ({compared} pixels in hue bins)",
              worst <= 16, detail or "ok")
    rep.check(f"{tif.name} not blank", y.max() > y.min() or e_lum.max() == e_lum.min(),
              f"display range {y.min():.0f}..{y.max():.0f}")


def check_scene(scene: str, wd: Path, env, rep: Report) -> None:
    res = wd / "results" / "hard" / scene
    sc = yaml.safe_load((ROOT / "scenes" / "hard" / scene / "scene.yaml").read_text())
    stages = {}
    for pic in sorted(res.glob("*.hdr")):
        px = picture_ok(pic, env, rep)
        if px is not None:
            stages[pic.stem] = px
    rep.check("stages A-E present", all(s in stages for s in "ABCDE"), ", ".join(stages))
    exr = res / "E.exr"
    if rep.check("E.exr present", exr.exists()):
        import OpenImageIO as oiio
        a = oiio.ImageBuf(str(exr)).get_pixels(oiio.FLOAT)
        rep.check("E.exr finite, >= 0", np.isfinite(a).all() and (a >= 0).all())
    tifs = sorted(res.glob("E_*.tif"))
    if rep.check("tone-mapped TIFF present", bool(tifs)) and "E" in stages:
        for t in tifs:
            tiff_monotonic(t, stages["E"], rep)
        for png in sorted(res.glob("E_*.png")):
            import OpenImageIO as oiio
            b = oiio.ImageBuf(str(png))
            rep.check(f"{png.name} opens", not b.has_error, b.geterror())
    # rays: every render size of the run, as the workflow made them
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    cfg.update(CONFIG)
    W, H = CONFIG["output"]["width"], CONFIG["output"]["height"]
    renders = {"A": (1, 0.0), "os1": (1, cfg["jitter"])}
    for s in "CDE":
        f = cfg["stages"][s]["factor"]
        renders[f"os{f}"] = (f, cfg["jitter"])
    for name, (f, j) in renders.items():
        ok, detail = first_last_rows(W * f, H * f, j, cfg["seed"], sc["viewpoint"], cfg["view"])
        rep.check(f"render {name}: no row sample crosses a pole", ok, detail)
    if scene == "sun_window" and "A" in stages:
        # the sun: at the centre of stage A's pixel (7, 15) (scenes/hard/sun_window/sun.rad),
        # conserved (rules/suns.smk): the pixel holds the disc's traced flux over its own
        # solid angle (traced as it is, suns.conserve off: its whole luminance)
        lum = hdrio.luminance(stages["A"])
        h = lum.shape[0] // 2
        samples = res / "suns" / "samples.json"
        if samples.is_file():
            flux = sunsplat.samples_flux(json.loads(samples.read_text())) @ hdrio.LUM_WEIGHTS
            want = hdrio.EFFICACY * flux / sunsplat.cell_solid_angles(W, h)[7]
        else:
            want = np.array([1e9, 1e9]) * 0.88
        for i, (eye, band) in enumerate((("left", lum[:h]), ("right", lum[h:]))):
            r, c = np.unravel_index(np.argmax(band), band.shape)
            ring = np.delete(band[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2].ravel(), 4)
            rep.check(f"A {eye} eye: the sun's pixel beside the room",
                      (r, c) == (7, 15) and abs(band.max() / want[i] - 1) < 0.02
                      and ring.max() < 1e-2 * band.max(),
                      f"{band.max():.3g} cd/m2 at ({r}, {c}) (its share of the sun: "
                      f"{want[i]:.3g}), neighbours <= {ring.max():.3g}")
        # the tone mapper on that picture (1e9 next to 10 cd/m2): a valid, monotonic TIFF
        tif = wd / "A_sun.tif"
        p = subprocess.run([str(BIN / "devtone"), "-h", "-s", "-w", "-stack", "2",
                            str(res / "A.hdr"), str(tif)], capture_output=True, text=True)
        if rep.check("devtone on stage A (the sun's pixel)", p.returncode == 0, p.stderr.strip()):
            tiff_monotonic(tif, stages["A"], rep)
    if scene == "small_lamps" and (res / "suns" / "samples.json").is_file():
        # four lamps far smaller than a pixel (scenes/hard/small_lamps/lamps.rad), conserved
        # (radpano/lamps.py): each stage less the same stage without them holds, over the
        # pixels' solid angles, the lamps' traced flux in both eyes
        flux = sunsplat.samples_flux(json.loads((res / "suns" / "samples.json").read_text()))
        for s in "ABCDEF":
            if s not in stages or not (res / "nosun" / f"{s}.hdr").is_file():
                continue
            h = stages[s].shape[0] // 2
            om = sunsplat.cell_solid_angles(stages[s].shape[1], h)[:, None]
            add = hdrio.luminance(stages[s]) - hdrio.luminance(
                hdrio.read_with_pvalue(res / "nosun" / f"{s}.hdr", env))
            for i, eye in enumerate(("left", "right")):
                got = float((add[i * h:(i + 1) * h] * om).sum())
                want = float(hdrio.EFFICACY * flux[i] @ hdrio.LUM_WEIGHTS)
                rep.check(f"{s} {eye} eye: the small lamps' flux held",
                          abs(got / want - 1) < 0.01, f"{got:.4g} of {want:.4g} lx")
    if scene == "poles_seam" and "B" in stages:
        lum = hdrio.luminance(stages["B"])
        h = lum.shape[0] // 2
        for eye, band in (("left", lum[:h]), ("right", lum[h:])):
            top, bottom = band[0].max(), band[-1].max()
            rep.check(f"B {eye} eye: zenith lamp in the first row, not the last",
                      top > 10 * bottom, f"first row max {top:.3g}, last row max {bottom:.3g}")
        for s in "CDE":
            if s not in stages:
                continue
            lum = hdrio.luminance(stages[s])
            steps = np.abs(np.diff(lum, axis=1)).mean(axis=0)
            seam = np.abs(lum[:, 0] - lum[:, -1]).mean()
            rep.check(f"{s}: the seam joins like its neighbours", seam <= 3 * steps.max() + 1e-9,
                      f"seam {seam:.3g}, largest neighbour step {steps.max():.3g}")


def main(argv=None) -> int:  # noqa: C901
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="*", help="names under scenes/hard/ (default: all)")
    ap.add_argument("--workdir", type=Path, help="keep the runs here (default: a temp dir)")
    ap.add_argument("--keep", action="store_true", help="do not delete the temp dir")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--check-only", action="store_true",
                    help="only check the results already in --workdir")
    args = ap.parse_args(argv)
    scenes = args.scenes or sorted(p.parent.name for p in
                                   (ROOT / "scenes" / "hard").glob("*/scene.yaml"))
    env = radenv.radiance_env("pyradiance")
    base = args.workdir or Path(tempfile.mkdtemp(prefix="radpano-hard-"))
    reports = []
    for scene in scenes:
        rep = Report(scene)
        t = time.time()
        p = (subprocess.CompletedProcess([], 0, "", "") if args.check_only else
             run_scene(scene, base / scene, args.cores))
        ok = rep.check("snakemake all", p.returncode == 0,
                       f"{time.time() - t:.0f} s" if p.returncode == 0 else
                       (p.stdout + p.stderr)[-1500:])
        if ok:
            check_scene(scene, base / scene, env, rep)
        reports.append(rep)
        print(f"== hard/{scene}: {'PASS' if rep.passed else 'FAIL'}", flush=True)
        for name, good, detail in rep.rows:
            print(f"  {'ok  ' if good else 'FAIL'} {name}{': ' + detail if detail else ''}",
                  flush=True)
    summary = {r.scene: r.passed for r in reports}
    (base / "hard_summary.json").write_text(json.dumps(
        {r.scene: [{"check": n, "ok": o, "detail": d} for n, o, d in r.rows] for r in reports},
        indent=1))
    print(json.dumps(summary))
    if not args.workdir and not args.keep and all(summary.values()):
        shutil.rmtree(base, ignore_errors=True)
    else:
        print(f"runs kept in {base}")
    return 0 if all(summary.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
