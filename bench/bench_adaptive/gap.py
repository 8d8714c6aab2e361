"""The gap step: where stage F's perceptual gap to E comes from: its samples' values, or
their number.

F's RMSE is E's, its HDR-FLIP is not (the runs step), and nearly all of that gap lies in
the pixels F left at one sample. In a finished run of the runs step
(bench/out/adaptive_<size>/, threshold ADAPTIVE_GAP_THRESHOLD, default 8) this separates
the causes, each picture against the run's converged reference, HDR-FLIP at the headset
panorama's 16 pixels per degree (metrics.flip_map, solid-angle weighted), the part from the
unrefined pixels apart:

  F            the run's stage F;
  F, D values  F's subpixels (the same lists, the same rays) with the values D's render
               has for them instead of F's own: what is left is the sampling (which rays,
               how many), what goes is the ambient cache's part (F's tiles grow their cache
               from fewer rays, in passes);
  F, D values, k a pixel   the same with k of D's nine subpixels (ADAPTIVE_GAP_K, default
               "2 4 9") in every unrefined pixel instead of one (its first-pass subpixel
               and the next k − 1 in steps of 4 through the nine: spread over the pixel):
               how the gap falls with the rays the flat regions get (k = 9 must give
               E's pixels exactly: the replay's own check);
  F, wider r   the unrefined pixels reconstructed with a wider Gaussian (radius r output
               pixels, ADAPTIVE_GAP_RADII, default "0.8 1.1") over the same samples, the
               refined pixels as F has them: if the one sample's noise were the gap,
               averaging the neighbours' samples would close part of it;
  F, plane s   the unrefined pixels' value the centre of a plane fitted (least squares,
               Gaussian weights of width s = ADAPTIVE_GAP_PLANE, default 0.8 px) to the
               first-pass samples of the pixel and its 8 neighbours at their subpixels'
               places: what a reconstruction that knows the one sample's place on a
               gradient would buy (a diagnostic here, not a tool);

how far D's nine subpixels of an unrefined pixel spread about their mean (relative
standard deviation of their luminance) and how much of that spread a linear gradient
across the pixel explains (a plane through the nine at their places, least squares), and
the unrefined pixels' part of the gap by their distance (in pixels, 8-neighbour steps)
to the nearest refined pixel: at the marks' borders (the criterion just missed them) or
spread over the flat regions. The map of F's FLIP minus E's (the refined pixels blank,
the top eye) goes to bench/out/adaptive_gap_<size>/gap.png.

    ADAPTIVE_STEPS=gap ADAPTIVE_SIZES="256 1024" .venv/bin/python bench/run.py adaptive
"""
from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import numpy as np

from radpano import hdrio, metrics, radenv

from .shared import HEADSET_PPD as PPD
from .shared import OUT, RECORD_FLOATS, ROOT, asked_sizes, refined, results, sample_spans

AASPLAT = ROOT / "build" / "bin" / "aasplat"


def pass_files(variant: Path) -> list[tuple[Path, Path]]:
    """(list, samples) of every pass the run traced, in order."""
    out = []
    k = 0
    while (variant / f"pass{k}.list").exists():
        out.append((variant / f"pass{k}.list", variant / f"pass{k}.smp"))
        k += 1
    if not out:
        raise SystemExit(f"no pass lists in {variant}")
    return out


def read_list(path: Path) -> np.ndarray:
    """N × 2 (row, column) subpixels of D's grid."""
    text = path.read_text().split()
    return np.array(text, dtype=np.int64).reshape(-1, 2)


def records(smp: Path, count: int) -> list[tuple[np.ndarray, bytes]]:
    """A pass's `count` sample records: the 7 floats and the tab-ended modifier."""
    raw = smp.read_bytes()
    spans = sample_spans(smp, raw)
    if len(spans) != count:
        raise SystemExit(f"{smp}: {len(spans)} records, its list names {count}")
    return [(np.frombuffer(raw, dtype=np.float32, count=RECORD_FLOATS, offset=a).copy(),
             raw[a + 4 * RECORD_FLOATS:b]) for a, b in spans]


def with_values(smp: Path, subpixels: np.ndarray, values: np.ndarray, out: Path) -> None:
    """A copy of a pass's samples with each record's colour replaced by `values` at its
    subpixel (geometry and modifier kept)."""
    buf = bytearray()
    for (rec, name), (r, c) in zip(records(smp, len(subpixels)), subpixels):
        rec[:3] = values[r, c]
        buf += rec.tobytes() + name
    out.write_bytes(bytes(buf))


def more_subpixels(first: Path, mask: np.ndarray, factor: int, k: int) -> np.ndarray:
    """For every pixel not in `mask`: k − 1 more of its subpixels after its first-pass one,
    in steps of 4 through the pixel's factor² subpixels (all differ where factor² is odd)."""
    sub = read_list(first)
    rows, cols = sub[:, 0] // factor, sub[:, 1] // factor
    keep = ~mask[rows, cols]
    n = factor * factor
    if math.gcd(4, n) != 1 or not 1 <= k <= n:
        raise SystemExit(f"ADAPTIVE_GAP_K {k}: needs 1 ≤ k ≤ {n} and a factor² coprime with "
                         f"4 (D's factor is {factor})")
    index = (sub[keep, 0] % factor) * factor + sub[keep, 1] % factor
    out = []
    for j in range(1, k):
        nxt = (index + 4 * j) % n
        out.append(np.stack([rows[keep] * factor + nxt // factor,
                             cols[keep] * factor + nxt % factor], axis=1))
    if not out:
        return np.zeros((0, 2), dtype=np.int64)
    both = np.concatenate(out)
    return both[np.lexsort((both[:, 1], both[:, 0]))]     # a list runs in rtrace's order


def write_samples(subpixels: np.ndarray, values: np.ndarray, lst: Path, smp: Path) -> None:
    """A pass of D's values at `subpixels`: its list and its records (no geometry)."""
    lst.write_text("".join(f"{r} {c}\n" for r, c in subpixels))
    rec = np.zeros((len(subpixels), RECORD_FLOATS), dtype=np.float32)
    rec[:, :3] = values[subpixels[:, 0], subpixels[:, 1]]
    smp.write_bytes(b"".join(r.tobytes() + b"void\t" for r in rec))


def plane_fit(first: tuple[Path, Path], size: int, factor: int, width: float) -> np.ndarray:
    """size × size × 3: each pixel's value at its centre of a weighted least-squares plane
    through the first pass's samples of the pixel and its 8 neighbours (one each), placed
    at their subpixels' centres; each eye apart, the seam periodic, the poles' rows
    repeated."""
    subpixels = read_list(first[0])
    rows, cols = subpixels[:, 0] // factor, subpixels[:, 1] // factor
    value = np.zeros((size, size, 3))
    place = np.zeros((size, size, 2))
    if len(subpixels) != size * size:
        raise SystemExit(f"{first[0]}: {len(subpixels)} subpixels, not one a pixel")
    value[rows, cols] = [rec[:3] for rec, _ in records(first[1], len(subpixels))]
    place[rows, cols, 0] = (subpixels[:, 0] % factor + 0.5) / factor - 0.5
    place[rows, cols, 1] = (subpixels[:, 1] % factor + 0.5) / factor - 0.5
    half = size // 2
    out = np.zeros_like(value)
    for eye in (slice(0, half), slice(half, size)):
        v, pl = value[eye], place[eye]
        normal = np.zeros((half, size, 3, 3))
        rhs = np.zeros((half, size, 3, 3))
        for dy in (-1, 0, 1):
            near = np.clip(np.arange(half) + dy, 0, half - 1)
            for dx in (-1, 0, 1):
                q = np.roll(v[near], -dx, axis=1)
                qy = np.roll(pl[near, :, 0], -dx, axis=1) + dy
                qx = np.roll(pl[near, :, 1], -dx, axis=1) + dx
                wt = np.exp(-(qy ** 2 + qx ** 2) / width ** 2)
                basis = np.stack([np.ones_like(qy), qy, qx], axis=-1)
                normal += wt[..., None, None] * basis[..., :, None] * basis[..., None, :]
                rhs += wt[..., None, None] * basis[..., :, None] * q[..., None, :]
        out[eye] = np.linalg.solve(normal, rhs)[..., 0, :]
    return out


def splat(size: int, factor: int, radius: float, passes: list[tuple[Path, Path]],
          out: Path) -> None:
    args = [str(AASPLAT), "-x", str(size), "-y", str(size), "-f", str(factor),
            "-stack", "2", "-wrap", "-r", str(radius)]
    for lst, smp in passes:
        args += [str(lst), str(smp)]
    with open(out, "wb") as fh:
        subprocess.run(args, stdout=fh, check=True)


def distance_to(mask: np.ndarray, steps: int) -> np.ndarray:
    """8-neighbour steps to the nearest True pixel (0 on it), capped at steps + 1; each eye
    apart, the seam periodic."""
    half = mask.shape[0] // 2
    out = []
    for eye in (mask[:half], mask[half:]):
        d = np.where(eye, 0, steps + 1)
        reach = eye.copy()
        for k in range(1, steps + 1):
            grown = reach.copy()
            grown[1:] |= reach[:-1]
            grown[:-1] |= reach[1:]
            grown |= np.roll(grown, 1, axis=1) | np.roll(grown, -1, axis=1)
            d = np.where(grown & ~reach, k, d)
            reach = grown
        out.append(d)
    return np.vstack(out)


Spread = tuple[float, float, float]


def within_pixel(render: np.ndarray, mask: np.ndarray, factor: int) -> Spread:
    """Over the pixels not in `mask`: the median and 90th percentile of their factor²
    subpixels' relative spread (standard deviation of the luminance over its mean), and
    the share of the spread's sum of squares a plane across the pixel explains."""
    size = mask.shape[0]
    lum = render @ hdrio.LUM_WEIGHTS
    n = factor * factor
    sub = lum.reshape(size, factor, size, factor).transpose(0, 2, 1, 3).reshape(size, size, n)
    sub = sub[~mask]
    mean = sub.mean(axis=1, keepdims=True)
    if np.any(mean <= 0):
        sub, mean = sub[mean[:, 0] > 0], mean[mean[:, 0] > 0]
    rel = sub / mean - 1
    spread = rel.std(axis=1)
    yy, xx = np.meshgrid(np.arange(factor), np.arange(factor), indexing="ij")
    basis = np.stack([np.ones(n), yy.ravel() - yy.mean(), xx.ravel() - xx.mean()], axis=1)
    coef, *_ = np.linalg.lstsq(basis, rel.T, rcond=None)
    resid = rel - (basis @ coef).T
    explained = 1 - float((resid ** 2).sum() / (rel ** 2).sum())
    return float(np.median(spread)), float(np.percentile(spread, 90)), explained


def gap_map(gap: np.ndarray, mask: np.ndarray, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    half = gap.shape[0] // 2
    shown = np.where(mask, np.nan, gap)[:half]
    fig, ax = plt.subplots(figsize=(12, 6.5))
    im = ax.imshow(shown, cmap="magma", vmin=0, vmax=np.nanpercentile(shown, 99.5))
    ax.set_title("F's HDR-FLIP minus E's, solid-angle weighted (top eye; refined pixels "
                 "blank)")
    fig.colorbar(im, ax=ax, shrink=0.7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main() -> None:
    sizes = asked_sizes("256")
    t = os.environ.get("ADAPTIVE_GAP_THRESHOLD", "8")
    radii = [float(r) for r in os.environ.get("ADAPTIVE_GAP_RADII", "0.8 1.1").split()]
    ks = [int(k) for k in os.environ.get("ADAPTIVE_GAP_K", "2 4 9").split()]
    width = float(os.environ.get("ADAPTIVE_GAP_PLANE", "0.8"))
    env = radenv.radiance_env()
    for size in sizes:
        res = results(size)
        variant = res / "F" / f"t{t}"
        if not (variant / "F.hdr").exists() or not (res / "reference.hdr").exists():
            raise SystemExit(f"no finished run of the runs step with threshold {t} at {res}")
        scratch = OUT / f"adaptive_gap_{size}"
        scratch.mkdir(parents=True, exist_ok=True)
        render = hdrio.read_with_pvalue(res / "render_os3.hdr", env)
        factor = render.shape[0] // size
        if render.shape != (size * factor, size * factor, 3):
            raise SystemExit(f"{res / 'render_os3.hdr'}: {render.shape[:2]} is no multiple "
                             f"of {size} x {size}")
        passes = pass_files(variant)
        ref = hdrio.read_cd(res / "reference.hdr", env)
        weights = metrics.solid_angle_weights(size, size)
        total = weights.sum()
        mask = refined(variant, size, len(passes) - 1, factor)
        f_pic = hdrio.read_cd(variant / "F.hdr", env)
        ref_lum = ref @ hdrio.LUM_WEIGHTS
        edges = metrics.edge_mask(ref_lum, 0.1)

        def report(label: str, pic: np.ndarray) -> np.ndarray:
            fmap = metrics.flip_map(pic, ref, PPD)
            whole = (fmap * weights).sum() / total
            rest = (fmap * weights * ~mask).sum() / total
            p99 = np.percentile(fmap[~mask], 99)
            e = metrics.image_errors(pic @ hdrio.LUM_WEIGHTS, ref_lum, edges)
            print(f"  {label:20s} HDR-FLIP {whole:.5f}  unrefined pixels' part {rest:.5f} "
                  f"(their own p99 {p99:.4f})  1-PU21-SSIM {e['pu_ssim_err']:.5f}  rel RMSE "
                  f"{e['rel_rmse']:.5f}  edges {e['rel_rmse_edges']:.5f}")
            return fmap

        print(f"{size} x {size}, threshold {t}: {100 * (~mask).mean():.1f} % of the pixels "
              "unrefined")
        flip_e = report("E", hdrio.read_cd(res / "E.hdr", env))
        flip_f = report("F", f_pic)
        d_passes = []
        for k, (lst, smp) in enumerate(passes):
            copy = scratch / f"pass{k}_D.smp"
            with_values(smp, read_list(lst), render, copy)
            d_passes.append((lst, copy))
        splat(size, factor, 0.55, d_passes, scratch / "F_D.hdr")
        report("F, D values", hdrio.read_cd(scratch / "F_D.hdr", env))
        for k in ks:
            extra = more_subpixels(passes[0][0], mask, factor, k)
            lst, smp = scratch / f"more{k}.list", scratch / f"more{k}_D.smp"
            write_samples(extra, render, lst, smp)
            splat(size, factor, 0.55, d_passes + [(lst, smp)], scratch / f"F_D{k}.hdr")
            report(f"F, D values, {k} a px", hdrio.read_cd(scratch / f"F_D{k}.hdr", env))
            if k == factor * factor:        # every subpixel: E's pixels, bit for bit
                same = np.array_equal(hdrio.read_with_pvalue(scratch / f"F_D{k}.hdr", env),
                                      hdrio.read_with_pvalue(res / "E.hdr", env))
                print(f"    (every subpixel with D's values: E.hdr's pixels exactly: {same})")
        for r in radii:
            splat(size, factor, r, passes, scratch / f"F_r{r}.hdr")
            wide = hdrio.read_cd(scratch / f"F_r{r}.hdr", env)
            report(f"F, wider r {r}", np.where(mask[..., None], f_pic, wide))
        plane = plane_fit(passes[0], size, factor, width)
        exposure = hdrio.header_info(variant / "F.hdr", env)["exposure"]
        report(f"F, plane s {width}",
               np.where(mask[..., None], f_pic, plane * hdrio.EFFICACY / exposure))
        med, p90, explained = within_pixel(render, mask, factor)
        print(f"  D's {factor * factor} subpixels of an unrefined pixel about their mean: "
              f"{100 * med:.2f} % median, {100 * p90:.2f} % at the 90th percentile; a "
              f"gradient across the pixel explains {100 * explained:.0f} % of it")
        gap = (flip_f - flip_e) * weights / total
        gap_map(gap, mask, scratch / "gap.png")
        steps = 7
        dist = distance_to(mask, steps)
        print(f"  the gap {gap.sum():.5f}, from the unrefined pixels {gap[~mask].sum():.5f}; "
              "theirs by distance to the nearest refined pixel:")
        for k in range(1, steps + 2):
            sel = dist == k
            label = f"{k}" if k <= steps else f">{steps}"
            print(f"    {label:>3s} px: {100 * sel.mean():5.1f} % of the pixels, "
                  f"{gap[sel].sum():.5f} of the gap")
