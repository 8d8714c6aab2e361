"""Reference points: reading points.csv, tracing their luminance, finding their pixel.

Geometry follows view360stereo.cal (docs/DESIGN.md §D): azimuth 0 at the image centre
facing +X, Z up, over-under with the left eye (+IPD/2 to the left) on top; each half
spans altitude −90…+90° at row centres.
"""
from __future__ import annotations

import csv
import math
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radpano import hdrio, poles
from radpano.footprint import eye_ray_to, pixel_ray
from radpano.radenv import radiance_error

FIELDS = ["point", "x", "y", "z", "measured_cd_m2", "surface"]


@dataclass(frozen=True)
class Point:
    name: str
    pos: tuple[float, float, float]
    measured: float | None      # None: traced and reported, not fitted
    surface: str


class PointsError(ValueError):
    """A malformed points.csv."""


def load_points(path: Path) -> list[Point]:
    """The reference points of a scene, each with its measured luminance (cd/m²), or None
    where the measured_cd_m2 cell is empty (the point is traced and reported, not fitted)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise PointsError(f"{path}: no reference points")
    missing = set(FIELDS) - set(rows[0].keys())
    if missing:
        raise PointsError(f"{path}: missing column(s) {', '.join(sorted(missing))}")
    pts = []
    for i, r in enumerate(rows, start=2):
        try:
            pos = (float(r["x"]), float(r["y"]), float(r["z"]))
            cell = (r["measured_cd_m2"] or "").strip()
            measured = float(cell) if cell else None
        except ValueError as exc:
            raise PointsError(f"{path}: line {i}: {exc}") from exc
        if (not all(map(math.isfinite, pos))
                or measured is not None and not (math.isfinite(measured) and measured >= 0)):
            raise PointsError(f"{path}: line {i}: bad value in {dict(r)}")
        pts.append(Point(r["point"], pos, measured, r["surface"]))
    return pts


def spot_directions(d: np.ndarray, half_angle_deg: float, n: int) -> np.ndarray:
    """n unit vectors spread evenly (Fibonacci spiral) over a cone of half_angle about d.

    Models a spot luminance meter's acceptance angle; n = 1 gives d itself.
    """
    d = np.asarray(d, dtype=float)
    d = d / np.linalg.norm(d)
    if n == 1 or half_angle_deg <= 0:
        return d[None, :]
    # orthonormal basis (u, v, d)
    a = np.array([1.0, 0, 0]) if abs(d[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(d, a)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    k = np.arange(n) + 0.5
    cos_max = math.cos(math.radians(half_angle_deg))
    cos_t = 1 - (1 - cos_max) * k / n          # equal solid angle per sample
    sin_t = np.sqrt(1 - cos_t**2)
    phi = k * math.pi * (3 - math.sqrt(5))
    dirs = (cos_t[:, None] * d + sin_t[:, None] * (np.cos(phi)[:, None] * u
                                                   + np.sin(phi)[:, None] * v))
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


def trace_luminance(octree: Path, viewpoint: tuple[float, float, float], points: list[Point],
                    rtrace_opts: list[str], env: dict[str, str], spot_deg: float = 0.5,
                    samples: int = 8, cwd: Path | None = None) -> dict[str, float]:
    """Mean luminance (cd/m²) seen from the viewpoint toward each point over a spot.

    All rays go through one rtrace process, so they share its ambient cache. `cwd` is
    where rtrace runs (data files of the scene may be named relative to it).
    """
    vp = np.asarray(viewpoint, dtype=float)
    rays = []
    for p in points:
        for d in spot_directions(np.asarray(p.pos) - vp, spot_deg, samples):
            rays.append(f"{vp[0]:.9g} {vp[1]:.9g} {vp[2]:.9g} {d[0]:.9g} {d[1]:.9g} {d[2]:.9g}")
    lum = trace_rays(octree, rays, rtrace_opts, env, cwd)
    return {p.name: float(lum[i * samples:(i + 1) * samples].mean())
            for i, p in enumerate(points)}


def trace_rays(octree: Path | str, rays: list[str], rtrace_opts: list[str],
               env: dict[str, str], cwd: Path | None = None) -> np.ndarray:
    """The luminance (cd/m²) along each ray ("x y z dx dy dz" lines), all through one
    rtrace process (they share its ambient cache); RuntimeError with Radiance's fatal
    line if rtrace fails or returns another count."""
    out = subprocess.run(["rtrace", "-h", "-ov", "-faa", *rtrace_opts, str(octree)],
                         input="\n".join(rays) + "\n", env=env, capture_output=True,
                         text=True, cwd=cwd)
    if out.returncode != 0:
        raise RuntimeError(f"rtrace failed ({out.returncode}) on {octree}: {radiance_error(out.stderr)}")
    vals = np.array([[float(t) for t in line.split()] for line in out.stdout.splitlines()
                     if line.strip()])
    if vals.shape != (len(rays), 3):
        raise RuntimeError(f"rtrace returned {vals.shape} values for {len(rays)} rays")
    return hdrio.luminance(vals)


def eye_pixel(point: tuple[float, float, float], viewpoint: tuple[float, float, float],
              width: int, height: int, ipd: float, ex: float = 0.0, ez: float = 0.0,
              eye: str = "left", azimuth_deg: float = 0.0,
              pole: poles.Pole = None) -> tuple[int, int]:
    """(row, column) of the over-under picture whose ray passes closest to the point, in a
    panorama whose centre column faces azimuth_deg (0: +X), its eye offset faded toward
    the poles by `pole` (view.pole_merge, radpano/poles.py) as eqrays fades it.

    The eye position depends on the ray's direction (it sits on a circle round the neck),
    so the direction is found by fixed-point iteration from the neck's.
    """
    vp = np.asarray(viewpoint, dtype=float)
    p = np.asarray(point, dtype=float)
    _o, d = eye_ray_to(p, vp, ipd, ex, ez, eye, pole)
    half = height // 2
    fr, fc = _cell(d, width, half, azimuth_deg)
    col = round(fc) % width                     # wraps at the seam
    r_in = min(max(round(fr), 0), half - 1)
    r_in, col = _seeing_pixel(p, r_in, col, width, height, vp, ipd, ex, ez, eye,
                              azimuth_deg, pole)
    return (r_in if eye == "left" else half + r_in), col


def _cell(v: np.ndarray, width: int, half: int, azimuth_deg: float) -> tuple[float, float]:
    """The continuous (row in the half, column) a direction v falls on (direction_cells)."""
    r, c = direction_cells(np.asarray(v, dtype=float)[None, :], width, half, azimuth_deg)[0]
    return float(r), float(c)


def direction_cells(d: np.ndarray, width: int, half: int, azimuth_deg: float) -> np.ndarray:
    """(N, 2): the continuous (row in the half, column) each direction of d (N, 3) falls
    on, pixel centres at integers: eqrays' angles inverted, az = 2π((W−1)/2 − c)/W + A
    →  c = (W−1)/2 − (az − A)·W/2π, and within a half alt = ((half − 0.5 − r)/half − 0.5)·π
    →  r = half − 0.5 − (alt/π + .5)·half."""
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    az = np.arctan2(d[:, 1], d[:, 0]) - math.radians(azimuth_deg)
    alt = np.arcsin(np.clip(d[:, 2], -1.0, 1.0))
    return np.stack([half - 0.5 - (alt / math.pi + 0.5) * half,
                     (width - 1) / 2 - az * width / (2 * math.pi)], axis=1)


def _seeing_pixel(p: np.ndarray, r_in: int, col: int, width: int, height: int, vp, ipd: float,
                  ex: float, ez: float, eye: str, azimuth_deg: float,
                  pole: poles.Pole) -> tuple[int, int]:
    """Of the estimate and its eight neighbours, the pixel that sees p from its own eye
    position (each pixel's origin is set by its centre's angles, as eqrays sets it: with
    a pole merge the offset changes along a column, by up to a pixel's worth at a close
    ceiling): the one whose direction to p lies most nearly inside it."""
    half = height // 2
    best, score = (r_in, col), math.inf
    for dr in (0, -1, 1):
        for dc in (0, -1, 1):
            r, c = r_in + dr, (col + dc) % width
            if not 0 <= r < half:
                continue
            o, _ = pixel_ray(r, c, width, height, vp, ipd, ex, ez, azimuth_deg, eye, pole)
            fr, fc = _cell(p - o, width, half, azimuth_deg)
            off = max(abs(fr - r), abs((fc - c + width / 2) % width - width / 2))
            if off < score - 1e-12:
                best, score = (r, c), off
    return best


def image_luminance(picture: Path, points: list[Point], viewpoint, ipd: float, ex: float,
                    ez: float, env: dict[str, str], eye: str = "left",
                    azimuth_deg: float = 0.0, pole: poles.Pole = None) -> dict[str, float]:
    """Luminance (cd/m²) of each point's pixel in a stage picture (EXPOSURE undone) whose
    centre column faces azimuth_deg, its eye offset faded by `pole` (eye_pixel)."""
    info = hdrio.header_info(picture, env)
    rgb = hdrio.read_with_pvalue(picture, env)
    h, w, _ = rgb.shape
    pix = point_pixels(points, viewpoint, w, h, ipd, ex, ez, eye, azimuth_deg, pole)
    return {p.name: float(hdrio.luminance(rgb[r, c], info["exposure"]))
            for p, (r, c) in zip(points, pix)}


def point_pixels(points: list[Point], viewpoint, width: int, height: int, ipd: float,
                 ex: float, ez: float, eye: str = "left", azimuth_deg: float = 0.0,
                 pole: poles.Pole = None) -> list[tuple[int, int]]:
    """Each point's (row, column) in a width x height stage picture (eye_pixel)."""
    return [eye_pixel(p.pos, viewpoint, width, height, ipd, ex, ez, eye, azimuth_deg, pole)
            for p in points]


MIN_SAMPLE_POINTS = 3     # fewer flat directions than this: the flattest are kept too
SKY_DISTANCE_M = 1e6      # where a direction that meets no surface has its point


def sample_points(octree: Path, viewpoint: tuple[float, float, float], rtrace_opts: list[str],
                  env: dict[str, str], grid: tuple[int, int], flatness: float,
                  size: tuple[int, int], azimuth_deg: float = 0.0,
                  samples: int = 24, spot_px: float = 1.0) -> tuple[list[Point], list[str]]:
    """Reference points for a scene that has none: n_az x n_alt directions from the
    viewpoint (altitudes -60..60 deg), each moved to the nearest pixel centre of the left
    eye of a `size` panorama facing azimuth_deg, and placed where its ray hits (or, where it
    meets no surface but a distant source shines, a sky, SKY_DISTANCE_M out); kept where
    the luminance over a spot of `spot_px` pixels round it (the widest stage footprint)
    varies by at most `flatness` (max - min over the mean). Where fewer than
    MIN_SAMPLE_POINTS directions are that flat (a textured interior), the flattest lit ones
    make up the number, said so: stage V checks each stage against the luminance traced
    over its own footprint, so a point on texture is checked fairly, only less sharply.
    Returns the points (nothing measured) and one line per direction left out or added."""
    n_az, n_alt = grid
    w, h = size
    half = h // 2
    vp = np.asarray(viewpoint, dtype=float)
    alts = np.linspace(-60, 60, n_alt) if n_alt > 1 else np.zeros(1)
    spot_deg = spot_px * 360.0 / w               # the widest footprint round the centre
    dirs, names = [], []
    for i in range(n_az):
        col = round(i * w / n_az) % w
        a = 2 * math.pi * ((w - 1) / 2 - col) / w + math.radians(azimuth_deg)
        for alt in alts:
            # the row whose centre is nearest: alt = ((half - 0.5 - r)/half - 0.5) * pi
            r = min(max(round(half - 0.5 - (float(alt) / 180 + 0.5) * half), 0), half - 1)
            e = ((half - 0.5 - r) / half - 0.5) * math.pi
            dirs.append(np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e),
                                  math.sin(e)]))
            names.append(f"c{col}_r{r}")
    rays = []
    for d in dirs:
        for s in [d[None, :], spot_directions(d, spot_deg, samples)]:  # noqa: B020
            for q in s:
                rays.append(f"{vp[0]:.9g} {vp[1]:.9g} {vp[2]:.9g} {q[0]:.9g} {q[1]:.9g} "
                            f"{q[2]:.9g}")
    out = subprocess.run(["rtrace", "-h", "-ovl", "-faa", *rtrace_opts, str(octree)],
                         input="\n".join(rays) + "\n", env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"rtrace failed ({out.returncode}) on {octree}: {radiance_error(out.stderr)}")
    vals = np.array([[float(t) for t in line.split()] for line in out.stdout.splitlines()
                     if line.strip()])
    per = 1 + samples
    if vals.shape != (len(rays), 4):
        raise RuntimeError(f"rtrace returned {vals.shape} values for {len(rays)} rays")
    pts_, skipped, uneven = [], [], []
    for k, (d, name) in enumerate(zip(dirs, names)):
        block = vals[k * per:(k + 1) * per]
        dist = float(block[0, 3])
        lum = hdrio.luminance(block[1:, :3])
        mean = float(lum.mean())
        distant = not (math.isfinite(dist) and 0 < dist < 1e10)
        if not mean > 0:
            skipped.append(f"{name}: black ({mean:g} cd/m2)" if not distant else
                           f"{name}: no surface hit and nothing shines there")
            continue
        # a direction that meets no surface sees a distant source (a sky, a ground glow):
        # its point is placed far out along the ray, where both eyes see the same thing
        pos = vp + d * (SKY_DISTANCE_M if distant else dist)
        point = Point(name, (float(pos[0]), float(pos[1]), float(pos[2])), None,
                      "distant source (sky)" if distant else "sample direction")
        spread = float(lum.max() - lum.min()) / mean
        if spread > flatness:
            skipped.append(f"{name}: not flat (spot varies {spread:.1%} > {flatness:.0%})")
            uneven.append((spread, point))
            continue
        pts_.append(point)
    if len(pts_) < MIN_SAMPLE_POINTS and uneven:
        extra = [p for _, p in sorted(uneven, key=lambda t: t[0])][:MIN_SAMPLE_POINTS - len(pts_)]
        skipped.append(f"only {len(pts_)} flat direction(s): the {len(extra)} flattest of the "
                       f"others kept too ({', '.join(p.name for p in extra)}; raise "
                       "validation.sample_flatness to keep more)")
        pts_ += extra
    return pts_, skipped


def read_reference_rows(path: Path) -> list[dict[str, float | str]]:
    """A closed form's points.csv as rows (x, y, z and measured_cd_m2 as floats), to
    compare with the rows the closed form gives (bin/sphere.py, bin/daylight.py)."""
    with open(path, newline="") as f:
        return [{**r, "x": float(r["x"]), "y": float(r["y"]), "z": float(r["z"]),
                 "measured_cd_m2": float(r["measured_cd_m2"])} for r in csv.DictReader(f)]


def write_reference_rows(rows: list[dict], path: Path) -> None:
    """A closed form's rows as points.csv (FIELDS; the numbers as Python writes them, so
    read_reference_rows gives the same rows back)."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)


def write_points(path: Path, plist: list[Point]) -> None:
    """A points.csv (FIELDS; an empty measured_cd_m2 where nothing was measured)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(FIELDS)
        for p in plist:
            w.writerow([p.name, f"{p.pos[0]:.6g}", f"{p.pos[1]:.6g}", f"{p.pos[2]:.6g}",
                        "" if p.measured is None else f"{p.measured:g}", p.surface])
