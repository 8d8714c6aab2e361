"""What a stage's pixel averages: its footprint, traced densely, for stage V.

A stage's pixel is not the luminance at a point: it is the scene's luminance averaged over
the pixel's footprint — A the pixel centre's ray; B one ray jittered in a box `jitter`
pixels wide; C, D, E the rays of a render `factor` times finer, each jittered in a box
`jitter` subpixels wide, weighted by the stage's Gaussian exp(−ρ²/R²) (ρ in output pixels,
|ρ| ≤ 4R: gaussfilt's taps); F E's Gaussian over the subset its passes traced. Next to an
edge at a coarse size the footprint holds both sides, and the pixel reads their mix.

Contract: `stage_footprint` gives a stage's footprint as `samples` offsets from the pixel
centre (in output pixels, drawn from the footprint's density with a fixed seed) and the
number of independent samples the stage's pixel itself averages (`n_eff`, Kish's
(Σw)²/Σw² of its weights; 1 for A, B and F, whose pixel may rest on one ray);
`footprint_rays` turns a point's pixel and a footprint into eqrays' rays (the same
geometry: docs/DESIGN.md §D, the eye's origin, the forward azimuth, jitter kept in its
eye's latitude band, the seam wrapping); `summarise` reduces traced luminances to the
footprint's mean, spread, extremes; `limit` is how far a stage's pixel may lie from the
footprint's mean by sampling alone: max(floor × mean, sigmas × σ × √(1/n_eff + 1/M)), and
for a one-ray pixel anything within the footprint's own range (widened by the floor).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radpano import poles


@dataclass(frozen=True)
class Footprint:
    stage: str
    offsets: np.ndarray      # (M, 2): (row, column) offsets from the pixel centre, px
    n_eff: float             # independent samples the stage's pixel averages


def gaussian_taps(factor: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The subpixel centres of a factor-N render round an output pixel's centre (output
    pixels) within 4R, and their weights exp(−ρ²/R²) (one axis)."""
    if factor < 1 or not radius > 0:
        raise ValueError(f"footprint: factor {factor} and radius {radius} must be positive")
    reach = math.ceil(4 * radius * factor) + 1
    k = np.arange(-reach - factor, reach + factor)
    s = (k + 0.5) / factor - 0.5
    s = s[np.abs(s) <= 4 * radius]
    return s, np.exp(-(s * s) / (radius * radius))


def stage_footprint(stage: str, factor: int, radius: float | None, jitter: float,
                    samples: int = 64, seed: int = 1, one_ray: bool = False) -> Footprint:
    """A stage's footprint (see the module's docstring): factor 1 and no radius is B (or
    A with jitter 0); a radius is C, D, E (and F with one_ray: its pixel may hold one
    sample, so n_eff is 1)."""
    if samples < 1:
        raise ValueError(f"footprint: samples {samples} must be at least 1")
    rng = np.random.default_rng([seed, samples, factor, int(1000 * jitter)])
    if radius is None:
        if jitter <= 0:
            return Footprint(stage, np.zeros((1, 2)), 1.0)
        # one ray, uniform in a box `jitter` pixels wide: stratified over the box
        n = max(1, round(math.sqrt(samples)))
        g = (np.arange(n) + 0.5) / n - 0.5
        off = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2) * jitter
        return Footprint(stage, off, 1.0)
    s, w = gaussian_taps(factor, radius)
    p = w / w.sum()
    rows = rng.choice(len(s), size=samples, p=p)
    cols = rng.choice(len(s), size=samples, p=p)
    box = jitter / factor
    off = np.stack([s[rows], s[cols]], -1) + (rng.random((samples, 2)) - 0.5) * box
    n_axis = w.sum() ** 2 / (w * w).sum()
    return Footprint(stage, off, 1.0 if one_ray else float(n_axis * n_axis))


def pixel_ray(row: float, col: float, width: int, height: int, viewpoint, ipd: float,
              ex: float, ez: float, azimuth_deg: float, eye: str,
              pole: poles.Pole = None) -> tuple[np.ndarray, np.ndarray]:
    """Origin and direction of the ray through the continuous position (row, col) of an
    eye's half (row 0 its top, col 0 the left edge's pixel centre), as eqrays traces it
    (with -pole: the eye offset faded, radpano/poles.py)."""
    half = height // 2
    az = 2 * math.pi * ((width - 1) / 2 - col) / width + math.radians(azimuth_deg)
    alt = ((half - 0.5 - row) / half - 0.5) * math.pi
    d = np.array([math.cos(az) * math.cos(alt), math.sin(az) * math.cos(alt), math.sin(alt)])
    return eye_origin(az, alt, d, viewpoint, ipd, ex, ez, eye, pole), d


def eye_origin(az: float, alt: float, d: np.ndarray, viewpoint, ipd: float, ex: float,
               ez: float, eye: str, pole: poles.Pole = None) -> np.ndarray:
    """Where eqrays starts the ray of direction d (world azimuth az, altitude alt, in
    radians): the neck's point, ex along d, the eye's half IPD to its side faded toward
    the poles, ez up the view's vertical."""
    ey = (ipd / 2 if eye == "left" else -ipd / 2) * poles.fade(alt, pole)
    return (np.asarray(viewpoint, dtype=float) + ex * d
            + ey * np.array([-math.sin(az), math.cos(az), 0.0])
            + ez * np.array([-math.cos(az) * math.sin(alt), -math.sin(az) * math.sin(alt),
                             math.cos(alt)]))


def eye_ray_to(point, viewpoint, ipd: float, ex: float, ez: float, eye: str,
               pole: poles.Pole = None, iterations: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """(origin, unit direction) of the ray eqrays would trace toward a world point from
    `eye`: the origin depends on the direction (eye_origin), so the direction is found by
    fixed-point iteration from the neck's."""
    vp = np.asarray(viewpoint, dtype=float)
    p = np.asarray(point, dtype=float)
    d = p - vp
    o = vp
    for _ in range(iterations):
        d = d / np.linalg.norm(d)
        az = math.atan2(d[1], d[0])
        alt = math.asin(max(-1.0, min(1.0, d[2])))
        o = eye_origin(az, alt, d, vp, ipd, ex, ez, eye, pole)
        d = p - o
    return o, d / np.linalg.norm(d)


def footprint_rays(pixel: tuple[int, int], fp: Footprint, width: int, height: int,
                   viewpoint, ipd: float, ex: float, ez: float,
                   azimuth_deg: float, pole: poles.Pole = None) -> list[str]:
    """rtrace's input lines for a footprint round an over-under pixel (row, col): the
    eye by the row's half, rows kept inside the half (jitter never crosses a pole)."""
    half = height // 2
    r0, c0 = pixel
    eye = "left" if r0 < half else "right"
    r_in = r0 - (0 if eye == "left" else half)
    out = []
    for dr, dc in fp.offsets:
        r = min(max(r_in + dr, -0.5), half - 0.5)
        o, d = pixel_ray(r, (c0 + dc) % width, width, height, viewpoint, ipd, ex, ez,
                         azimuth_deg, eye, pole)
        out.append(" ".join(f"{x:.9g}" for x in (*o, *d)))
    return out


def summarise(lum: np.ndarray, n_eff: float) -> dict[str, float]:
    """A footprint's traced luminances as its mean, standard deviation, extremes."""
    lum = np.asarray(lum, dtype=float)
    return {"mean": float(lum.mean()), "std": float(lum.std()), "min": float(lum.min()),
            "max": float(lum.max()), "samples": int(lum.size), "n_eff": float(n_eff)}


def limit(fp: dict[str, float], floor: float, sigmas: float) -> float:
    """How far a stage's pixel may lie from its footprint's mean by sampling alone."""
    n = max(float(fp["n_eff"]), 1.0)
    m = max(int(fp["samples"]), 1)
    return max(floor * abs(fp["mean"]), sigmas * fp["std"] * math.sqrt(1 / n + 1 / m))


def within(pixel: float, fp: dict[str, float], floor: float, sigmas: float) -> bool:
    """Whether the pixel agrees with its footprint (see the module's docstring)."""
    if abs(pixel - fp["mean"]) <= limit(fp, floor, sigmas):
        return True
    one_ray = float(fp["n_eff"]) <= 1.0
    return one_ray and fp["min"] * (1 - floor) <= pixel <= fp["max"] * (1 + floor)


def trace_footprints(octree: str, ambient: str | None, pixels: dict[str, tuple[int, int]],
                     footprints: list[Footprint], size: tuple[int, int], viewpoint,
                     view: dict[str, float], azimuth_deg: float, rtrace_opts: list[str],
                     env: dict[str, str]) -> dict[str, dict[str, dict[str, float]]]:
    """stage -> point -> summarise() of the luminance traced over that stage's footprint
    round the point's pixel, all in one rtrace run from a private copy of `ambient` (the
    overture's frozen ambient file, so the traces share the stages' lighting solution)."""
    import shutil
    import tempfile

    from radpano.points import trace_rays

    w, h = size
    pole = poles.pole_range(view)
    rays: list[str] = []
    spans: list[tuple[str, str, int, int, float]] = []
    for fp in footprints:
        for name, px in pixels.items():
            lines = footprint_rays(px, fp, w, h, viewpoint, view["ipd"], view["ex"],
                                   view["ez"], azimuth_deg, pole)
            spans.append((fp.stage, name, len(rays), len(rays) + len(lines), fp.n_eff))
            rays += lines
    with tempfile.TemporaryDirectory() as tmp:
        amb_opts: list[str] = []
        if ambient:
            copy = f"{tmp}/footprints.amb"
            shutil.copyfile(ambient, copy)
            amb_opts = ["-af", copy]
        lum = trace_rays(octree, rays, [*rtrace_opts, *amb_opts], env)
    out: dict[str, dict[str, dict[str, float]]] = {}
    for stage, name, a, b, n_eff in spans:
        out.setdefault(stage, {})[name] = summarise(lum[a:b], n_eff)
    return out
