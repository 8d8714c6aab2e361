"""The runs step: stage F (adaptive anti-aliasing) against B, D and E on the office, at
several sizes.

For each size (over-under, square; ADAPTIVE_SIZES, default "128 256") the workflow runs in
bench/out/adaptive_<size>/ with the default config at that size: stages B, D, E, stage F
at each of ADAPTIVE_THRESHOLDS (default "4 8 16 32", PU21 units) and the accuracy
study's converged reference (the same overture, jittered at 6x, box-reduced). Each
picture against the reference: rays per output pixel (the render's primary rays, the
overture's left out: it is shared by every stage), the render's CPU seconds (exact,
bash's `time` of every job: the tiles for B/D/E, every pass's tiles and aamark for F;
plus the filter: gaussfilt for E and D, aasplat for F), relative RMSE over the picture
and over the edge pixels (the reference's top 10 % log-gradient), and 1 − PU21-SSIM, as
radpano/metrics.py computes them for accuracy.csv, and HDR-FLIP at the headset's panorama
density (5760 px over 360°: 16 pixels per degree, as if each picture were a patch of the
headset-size panorama). The overture and the photon map (shared by every stage) are
printed apart. Every row goes to bench/out/adaptive.csv and the figures against size to
bench/out/adaptive.png (rays per pixel, render CPU, the errors).

ADAPTIVE_REUSE=1 reads the runs already in bench/out/adaptive_<size>/ (each threshold
found there) without running the workflow: to re-evaluate them, or to join sizes measured
in separate invocations into one table, fit and plot.

Then the extrapolation to the Quest 2's 5760²: F's rays per pixel fitted two ways,
a + b / size (the edge pixels' share falls as 1 / size: edges are lines) and
1 + c · size^−p (a power law of the refined share), each also fitted without the largest
size to see how well it predicts it; every stage's CPU scaled by its rays (its CPU per ray
at the largest size it was measured at: an upper bound where the CPU per ray falls with
size, as it does here while the overture's ambient cache fills in).

    ADAPTIVE_STEPS=runs ADAPTIVE_SIZES="128 256" .venv/bin/python bench/run.py adaptive
"""
from __future__ import annotations

import csv
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import yaml

from radpano import costs, hdrio, metrics, radenv

from .shared import (HEADSET, HEADSET_PPD, OUT, RES, ROOT, SNAKEMAKE, asked_sizes, refined,
                     results, run_dir)


def run_size(size: int, thresholds: list[str], cores: int) -> Path:
    work = run_dir(size)
    work.mkdir(parents=True, exist_ok=True)
    cfg = work / "bench-config.yaml"
    cfg.write_text(yaml.safe_dump({"output": {"width": size, "height": size}}))
    targets = [f"{RES}/{s}.hdr" for s in "BDE"] + [f"{RES}/reference.hdr"]
    targets += [f"{RES}/F/t{t}/F.hdr" for t in thresholds]
    env = dict(os.environ)
    env.setdefault("SOURCE_DATE_EPOCH", "1797510995")
    subprocess.run([SNAKEMAKE, *targets, "-s", str(ROOT / "Snakefile"), "-d", str(work),
                    "--cores", str(cores), "--rerun-incomplete", "--configfile", str(cfg)],
                   check=True, env=env,
                   stdout=subprocess.DEVNULL)
    return results(size)


def cpu(res: Path, jobs: list[str]) -> float:
    return sum(costs.read_cpu(str(res / "cpu" / f"{j}.txt"))["cpu_time"] for j in jobs)


def rows_of(res: Path, size: int, thresholds: list[str], tiles: int, passes: int,
            factor: int, env) -> list[dict]:
    ref = hdrio.read_luminance(res / "reference.hdr", env)
    edges = metrics.edge_mask(ref, 0.1)
    px = size * size
    tile_jobs = lambda n: [f"render_{n}_{i}" for i in range(tiles)]  # noqa: E731
    entries = [("B", res / "B.hdr", size * size, cpu(res, tile_jobs("os1")), 0.0),
               ("D", res / "D.hdr", 9 * px, cpu(res, tile_jobs("os3")), cpu(res, ["filter_D"])),
               ("E", res / "E.hdr", 9 * px, cpu(res, tile_jobs("os3")), cpu(res, ["filter_E"]))]
    for t in thresholds:
        v = f"t{t}"
        jobs = ([f"F_first_{v}"] + [f"F_trace_{v}_{k}_{i}" for k in range(passes + 1)
                                    for i in range(tiles)] +
                [f"F_mark_{v}_{k}" for k in range(1, passes + 1)])
        rays = costs.read_count(str(res / "F" / v / "rays.txt"))
        entries.append((f"F {v}", res / "F" / v / "F.hdr", rays, cpu(res, jobs),
                        cpu(res, [f"F_splat_{v}"])))
    rows = []
    ref_rgb = hdrio.read_cd(res / "reference.hdr", env)
    weights = metrics.solid_angle_weights(*ref.shape)
    for name, pic, rays, render, filt in entries:
        lum = hdrio.read_luminance(pic, env)
        e = metrics.image_errors(lum, ref, edges)
        fmap = metrics.flip_map(hdrio.read_cd(pic, env), ref_rgb, HEADSET_PPD)
        e["flip"] = float((fmap * weights).sum() / weights.sum())
        if name == "E":
            e_map = fmap
        if name.startswith("F"):
            # the mean FLIP's part from the pixels F refined, and E's from the same pixels
            ref_px = refined(res / "F" / name.split()[1], size, passes, factor)
            part = lambda m: float((m * weights * ref_px).sum() / weights.sum())  # noqa: E731
            e["flip_refined"], e["flip_refined_E"] = part(fmap), part(e_map)
            e["flip_E"] = float((e_map * weights).sum() / weights.sum())
            e["refined_share"] = float(ref_px.mean())
        rows.append({"size": size, "stage": name, "rays_px": rays / px, "render_cpu": render,
                     "filter_cpu": filt, **e})
    return rows


def reused_thresholds(size: int, wanted: list[str]) -> list[str]:
    """The thresholds of `wanted` whose F picture the run at `size` already holds."""
    res = results(size)
    if not (res / "reference.hdr").exists():
        raise SystemExit(f"ADAPTIVE_REUSE: no finished run at {res} (no reference.hdr)")
    found = [t for t in wanted if (res / "F" / f"t{t}" / "F.hdr").exists()]
    if not found:
        raise SystemExit(f"ADAPTIVE_REUSE: {res}/F holds none of thresholds {wanted}")
    return found


def plot(rows: list[dict], path: Path) -> None:
    """Rays per pixel, render CPU per pixel and the four errors against size, a line per stage;
    F's rays per pixel carried to the headset's size by the power law (dashed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("rays_px", "primary rays per pixel"),
              ("cpu_us_px", "render + filter CPU µs per pixel"),
              ("rel_rmse", "relative RMSE"), ("rel_rmse_edges", "relative RMSE, edges"),
              ("pu_ssim_err", "1 − PU21-SSIM"), ("flip", "HDR-FLIP (16 ppd)")]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    stages = sorted({r["stage"] for r in rows if r["stage"] != "overture"})
    for ax, (key, label) in zip(axes.ravel(), panels):
        for name in stages:
            rs = sorted((r for r in rows if r["stage"] == name), key=lambda r: r["size"])
            x = [r["size"] for r in rs]
            if key == "cpu_us_px":
                y = [1e6 * (r["render_cpu"] + r["filter_cpu"]) / r["size"] ** 2 for r in rs]
            else:
                y = [r[key] for r in rs]
            line, = ax.plot(x, y, "o-", label=name)
            if key == "rays_px" and name.startswith("F") and len(rs) >= 3 and min(y) > 1:
                # the power law of fit_rays carried to the headset's size, dashed
                fit = fit_rays(np.array(x, dtype=float), np.array(y), "power")
                xs = np.geomspace(x[0], HEADSET, 40)
                ax.plot(xs, [fit(v) for v in xs], "--", color=line.get_color(), lw=1)
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("picture size (over-under, square)")
        ax.set_title(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].axvline(HEADSET, color="grey", lw=0.8)
    axes[0, 0].text(HEADSET, 1.15, f"{HEADSET} ", color="grey", fontsize=8, va="bottom",
                    ha="right")
    axes[0, 0].legend(fontsize=8, loc="center left")
    fig.suptitle("Stage F against B, D and E on the office (reference: the accuracy study's)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fit_rays(sizes: np.ndarray, rays: np.ndarray, model: str):
    """F's rays per pixel as a function of size, least squares over the sizes given.

    "inverse": a + b / size (edges are lines: their pixels' share falls as 1 / size);
    "power": 1 + c · size^−p, a straight line in log–log of the refined share (rays − 1:
    pass 0's one ray a pixel is always traced), which needs no share that stays at any size.
    """
    if model == "inverse":
        b, a = np.polyfit(1 / sizes, rays, 1)
        return lambda s: a + b / s
    if np.any(rays <= 1):
        raise ValueError(f"the power law needs a refined share at every size: rays {rays}")
    slope, icept = np.polyfit(np.log(sizes), np.log(rays - 1), 1)
    return lambda s: 1 + math.exp(icept) * s ** slope


def extrapolate(rows: list[dict]) -> list[str]:
    """F's rays per pixel carried to HEADSET² by both models of fit_rays (each checked by
    fitting all sizes but the largest and predicting the largest), every stage's CPU per
    ray at the largest size it was measured at carried to HEADSET² by its rays."""
    out = []
    for name in sorted({r["stage"] for r in rows}):
        rs = sorted((r for r in rows if r["stage"] == name), key=lambda r: r["size"])
        s = np.array([r["size"] for r in rs], dtype=float)
        y = np.array([r["rays_px"] for r in rs])
        last = rs[-1]
        per_ray = (last["render_cpu"] + last["filter_cpu"]) / (last["rays_px"] * last["size"] ** 2)
        if name.startswith("F"):
            if len(rs) < 2:
                out.append(f"{name:8s} measured at one size only ({int(s[0])}): not carried")
                continue
            for model in ("inverse", "power"):
                if model == "power" and np.any(y <= 1):
                    out.append(f"{name:8s} power   not fitted: nothing refined at some size")
                    continue
                rp = fit_rays(s, y, model)(HEADSET)
                check = ""
                if len(rs) >= 3:
                    pred = fit_rays(s[:-1], y[:-1], model)(s[-1])
                    check = (f"; fitted without {int(s[-1])}, it predicts {pred:.3f} there "
                             f"(measured {y[-1]:.3f})")
                cpu_h = per_ray * rp * HEADSET * HEADSET / 3600
                out.append(f"{name:8s} {model:7s} rays/px at {HEADSET}^2: {rp:.3f}   CPU "
                           f"{cpu_h:.1f} h (1 core), {cpu_h / 2:.1f} h on 2, {cpu_h / 64:.2f} h "
                           f"on 64{check}")
            continue
        cpu_h = per_ray * y[-1] * HEADSET * HEADSET / 3600
        out.append(f"{name:8s} rays/px {y[-1]:.3f}   CPU {cpu_h:.1f} h (1 core), "
                   f"{cpu_h / 2:.1f} h on 2, {cpu_h / 64:.2f} h on 64 (its CPU per ray at "
                   f"{last['size']}^2)")
    return out


def main() -> None:
    sizes = asked_sizes("128 256")
    thresholds = os.environ.get("ADAPTIVE_THRESHOLDS", "4 8 16 32").split()
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    tiles, passes = cfg["tiles"], cfg["stages"]["F"]["max_passes"]
    env = radenv.radiance_env()
    reuse = os.environ.get("ADAPTIVE_REUSE") == "1"
    rows = []
    for size in sizes:
        if reuse:
            ts = reused_thresholds(size, thresholds)
            res = results(size)
        else:
            ts = thresholds
            res = run_size(size, ts, int(os.environ.get("ADAPTIVE_CORES", "2")))
        over, pm = cpu(res, ["overture"]), cpu(res, ["pmap_calibrated"])
        print(f"{size} x {size}: overture {over:.1f} CPU s, photon map {pm:.1f} CPU s "
              "(every stage's)")
        # the overture traces one ray per output pixel (overture.factor 1): carried to the
        # headset's size like a stage (the photon map does not grow with the picture)
        rows.append({"size": size, "stage": "overture", "rays_px": 1.0, "render_cpu": over,
                     "filter_cpu": 0.0})
        for r in rows_of(res, size, ts, tiles, passes, cfg["stages"]["D"]["factor"], env):
            rows.append(r)
            print(f"  {r['stage']:7s} rays/px {r['rays_px']:6.3f}  render CPU "
                  f"{r['render_cpu']:8.1f} s  filter {r['filter_cpu']:6.2f} s  rel RMSE "
                  f"{r['rel_rmse']:.4f}  edges {r['rel_rmse_edges']:.4f}  1-PU21-SSIM "
                  f"{r['pu_ssim_err']:.5f}  HDR-FLIP {r['flip']:.5f}"
                  + (f"\n          FLIP from the {100 * r['refined_share']:.1f} % refined pixels "
                     f"{r['flip_refined']:.5f} (E's {r['flip_refined_E']:.5f}), from the rest "
                     f"{r['flip'] - r['flip_refined']:.5f} (E's "
                     f"{r['flip_E'] - r['flip_refined_E']:.5f})" if "flip_refined" in r else ""))
    for line in extrapolate(rows):
        print(line)
    OUT.mkdir(parents=True, exist_ok=True)
    keys = ["size", "stage", "rays_px", "render_cpu", "filter_cpu", "rel_rmse",
            "rel_rmse_edges", "pu_ssim_err", "flip", "flip_E", "flip_refined", "flip_refined_E",
            "refined_share"]
    with open(OUT / "adaptive.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, restval="")
        w.writeheader()
        w.writerows(rows)
    plot(rows, OUT / "adaptive.png")
    print(f"rows: {OUT / 'adaptive.csv'}, figure: {OUT / 'adaptive.png'}")
