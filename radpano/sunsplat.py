"""Suns conserved: a sun smaller than a pixel holds its light in the pixels it covers.

A sun is a distant light source of half a degree; a panorama's pixel at the sizes the
workflow renders is 0.06° (5760 wide) to 11° (32 wide). Traced as it is, a pixel whose
ray happens to meet the disc holds the sun's whole luminance and its neighbours none:
at small sizes the sun is lost from most stages, at any size its flux is sampled, not
held. Here the renders never see a sun (the octrees' sun materials are `illum` with a
void alternate: shadow rays still find it, so it lights the scene as before, but view
rays, their reflections and transmissions pass through it to the sky behind), and its
light is added afterwards to each pixel by the exact share of the disc the pixel's
solid angle holds:

- `disc_directions` samples the sun's disc (a spherical cap of the source's angle)
  stratified, each sample an equal solid angle;
- `trace_samples` traces, from each eye's origin for that direction (eqrays' geometry,
  radpano.footprint.eye_origin), each sample twice at -ab 0 — through the octree with the
  sun visible and through the one without — so their difference is the sun's light as
  the eye sees it (glass transmission, a mullion across the disc), less the sky it hides;
- `cell_additions` gives each cell of a render grid (factor N times the output) the
  mean difference of the samples that fall in it times the disc's exact share of the
  cell (`disc_overlaps`): the cell's average, never above the sun's own radiance;
- `stage_additions` is what a stage's pixel adds: A and B the output cells; C, D, E (and
  F, E's Gaussian) the N× cells filtered by the stage's own filter command (gaussfilt or
  pfilt, on a strip of rows round the sun, with margins wider than its window), so the
  sun is spread as the stage spreads everything else, then scaled to the cells' flux
  (a gathering filter's weights, normalised per output pixel, spread a point's flux by
  a factor that depends on where in its cell the point lies: +21 % for E at 32²).

`pixadd` (tools/) adds the list to the stage picture, streaming. The flux is conserved:
Σ over the pixels of addition × solid angle = Σ over the samples of difference × solid
angle (the filters are photometric, their weights normalised).
"""
from __future__ import annotations

import json
import math
import subprocess
import tempfile
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from radpano import hdrio, poles
from radpano import lamps as lamps_
from radpano.footprint import eye_origin, eye_ray_to
from radpano.points import direction_cells
from radpano.radenv import radiance_error
from radpano.radscene import Primitive

SAMPLES = 1024                   # per sun and eye: stratified over the disc


class SunSplatError(RuntimeError):
    """The suns' light could not be traced or added."""


def hide(prims: Sequence[Primitive], names: set[str]) -> list[Primitive]:
    """The primitives with the `light` materials named made `illum` with a void
    alternate: a source for shadow rays, nothing for any other ray."""
    out = []
    for p in prims:
        if p.type == "light" and p.name in names:
            p = Primitive(p.modifier, "illum", p.name, ["void"], list(p.fargs[:3]))
        out.append(p)
    return out


def disc_directions(direction: Sequence[float], angle_deg: float,
                    n: int = SAMPLES) -> np.ndarray:
    """n directions (n a square) on the cap of full angle `angle_deg` round `direction`,
    stratified: a √n × √n grid mapped to equal solid angles (concentric rings in
    1 − cos θ, uniform in φ)."""
    k = int(round(math.sqrt(n)))
    if k * k != n or n < 1:
        raise SunSplatError(f"sun samples {n}: must be a square (a k x k grid)")
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    a = math.radians(angle_deg) / 2
    u = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    g = (np.arange(k) + 0.5) / k
    s, t = np.meshgrid(g, g, indexing="ij")
    cos_t = 1 - s.ravel() * (1 - math.cos(a))
    sin_t = np.sqrt(np.maximum(0.0, 1 - cos_t * cos_t))
    phi = 2 * math.pi * t.ravel()
    out = (cos_t[:, None] * d + sin_t[:, None] * (np.cos(phi)[:, None] * u
                                                  + np.sin(phi)[:, None] * v))
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def cap_solid_angle(angle_deg: float) -> float:
    """The solid angle of a disc of full angle `angle_deg` (sr)."""
    return 2 * math.pi * (1 - math.cos(math.radians(angle_deg) / 2))


def sample_count(angle_deg: float, finest_width: int, least: int = SAMPLES,
                 per_cell: int = 16) -> int:
    """Samples of a disc: at least `least`, and `per_cell` for each cell of the finest
    grid it covers (a render finest_width wide: its cells are (2π/width)² at most), as a
    square."""
    cell = (2 * math.pi / finest_width) ** 2
    n = max(least, math.ceil(per_cell * cap_solid_angle(angle_deg) / cell))
    return math.ceil(math.sqrt(n)) ** 2


def trace_samples(suns: list[dict[str, Any]], visible: str, hidden: str, viewpoint,
                  ipd: float, ex: float, ez: float, azimuth_deg: float, pole: poles.Pole,
                  rtrace_opts: list[str], env: Mapping[str, str],
                  n: int = SAMPLES, finest_width: int = 0,
                  lamps: Sequence[lamps_.Lamp] = ()) -> dict[str, Any]:
    """Each sun's and small lamp's samples for each eye: their directions and
    visible-minus-hidden radiances (RGB), and the solid angle each stands for. `suns`:
    plan.json's analysis sources of the suns (direction, angular_size_rad, material),
    traced from each eye's origin for the sample's direction (footprint.eye_origin); at
    least n samples a disc, more where it covers many cells of a render finest_width
    wide (sample_count). `lamps` (radpano.lamps): each traced from the origin eqrays
    gives the ray toward its centre (footprint.eye_ray_to), lamps.eye_samples' points.
    Every ray goes through one rtrace per octree."""
    out: dict[str, Any] = {"samples": n, "suns": [], "lamps": []}
    rays: list[str] = []
    slots: list[tuple[dict[str, Any], int, int]] = []      # (eye record, first, count)

    def add(rec: dict[str, Any], origins: np.ndarray, dirs: np.ndarray) -> None:
        slots.append((rec, len(rays), len(dirs)))
        rays.extend(" ".join(f"{x:.9g}" for x in (*o, *d)) for o, d in zip(origins, dirs))

    for s in suns:
        ang = math.degrees(float(s["angular_size_rad"]))
        k = sample_count(ang, finest_width, n) if finest_width else n
        dirs = disc_directions(s["direction"], ang, k)
        rec: dict[str, Any] = {"material": s["material"], "surface": s["surface"],
                               "direction": list(s["direction"]), "angle_deg": ang,
                               "samples": k, "omega_sr": cap_solid_angle(ang) / k,
                               "eyes": {}}
        az = np.arctan2(dirs[:, 1], dirs[:, 0])
        alt = np.arcsin(np.clip(dirs[:, 2], -1, 1))
        for eye in ("left", "right"):
            origins = np.array([eye_origin(a, b, d, viewpoint, ipd, ex, ez, eye, pole)
                                for a, b, d in zip(az, alt, dirs)])
            rec["eyes"][eye] = {"directions": dirs.tolist()}
            add(rec["eyes"][eye], origins, dirs)
        out["suns"].append(rec)
    for lamp in lamps:
        rec = {"material": lamp.material, "surface": lamp.surface, "type": lamp.type,
               "fargs": list(lamp.fargs), "centre": list(lamp.centre), "eyes": {}}
        for eye in ("left", "right"):
            o, _d = eye_ray_to(lamp.centre, viewpoint, ipd, ex, ez, eye, pole)
            try:
                smp = lamps_.eye_samples(lamp, o, finest_width, lamps_.LEAST)
            except lamps_.LampError as exc:
                raise SunSplatError(str(exc)) from exc
            e = {"origin": o.tolist(), "directions": smp["directions"].tolist(),
                 "omega": np.asarray(smp["omega"]).tolist()}
            if "disc" in smp:
                e["disc"] = smp["disc"]
            rec["eyes"][eye] = e
            add(e, np.broadcast_to(o, smp["directions"].shape), smp["directions"])
        out["lamps"].append(rec)
    if rays:
        text = "\n".join(rays) + "\n"
        vals = [_trace(o, text, rtrace_opts, env) for o in (visible, hidden)]
        for rec, first, count in slots:
            rec["difference"] = (vals[0][first:first + count]
                                 - vals[1][first:first + count]).tolist()
    return out


def _trace(octree: str, rays: str, opts: list[str], env: Mapping[str, str]) -> np.ndarray:
    cmd = ["rtrace", "-h", "-ov", *opts, octree]
    p = subprocess.run(cmd, input=rays, env=dict(env), capture_output=True, text=True)
    if p.returncode != 0:
        raise SunSplatError(f"rtrace on {octree} (the suns' and lamps' samples) failed "
                            f"({p.returncode}): {radiance_error(p.stderr)}")
    v = np.array([[float(x) for x in ln.split()[:3]] for ln in p.stdout.splitlines()
                  if ln.strip()])
    if v.shape != (rays.count("\n"), 3):
        raise SunSplatError(f"rtrace on {octree} gave {len(v)} values for "
                            f"{rays.count(chr(10))} samples")
    return v


def trace_options(plan_opts: list[str]) -> list[str]:
    """The plan's options for the suns' samples: no indirect light (-ab 0, no photon map,
    -av 0: the two traces differ only by the sun) and deterministic shadow rays (-dj 0,
    -ds 0; -dt 0 tests every source), the rest (-lr, -lw, -st, ...) as planned."""
    drop = {"-ab": 1, "-ap": 2, "-av": 3, "-dj": 1, "-ds": 1, "-dt": 1, "-aa": 1,
            "-ar": 1, "-ad": 1, "-as": 1, "-af": 1}
    out, i = [], 0
    while i < len(plan_opts):
        o = plan_opts[i]
        if o in drop:
            k = drop[o]
            if o == "-ap":              # -ap file [bandwidth ...]: the numbers after it
                j = i + 2
                while j < len(plan_opts) and not plan_opts[j].startswith("-"):
                    j += 1
                i = j
                continue
            i += 1 + k
            continue
        out.append(o)
        i += 1
    return [*out, "-ab", "0", "-av", "0", "0", "0", "-dj", "0", "-ds", "0", "-dt", "0"]


def cell_solid_angles(width: int, half: int) -> np.ndarray:
    """Each row's cell solid angle in an eye's half of a width x (2 half) grid (sr)."""
    r = np.arange(half)
    top = ((half - r) / half - 0.5) * math.pi
    bot = ((half - r - 1) / half - 0.5) * math.pi
    return 2 * math.pi / width * (np.sin(top) - np.sin(bot))


def disc_overlaps(direction: Sequence[float], angle_deg: float, width: int, half: int,
                  azimuth_deg: float, n: int = 48,
                  hits: Callable[[np.ndarray], np.ndarray] | None = None,
                  total: float | None = None,
                  across: bool = False) -> dict[tuple[int, int], float]:
    """(row in the half, col) → the solid angle of the disc inside that cell of a
    width x (2 half) grid. Each cell the disc's box in altitude and azimuth touches gets
    an n x n grid over its part of the box (weights cos(alt) dalt daz), its points inside
    the disc counted: a cell far larger than the disc is sampled at the disc's scale, one
    far smaller at its own. The total is made the cap's exact solid angle. With `hits`
    (directions → whether each meets a shape inside the disc: radpano.lamps.overlaps)
    only those count, and the total is made `total` (None: left as counted). `across`:
    n is the grid's count across the whole disc instead, each cell's part getting its
    share of it (at least 32): the same resolution however many cells the disc covers (a
    lamp's shape at the headset's size). A disc round a pole: one fine grid over the
    polar cap instead."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    r = math.radians(angle_deg) / 2
    alt0 = math.asin(max(-1.0, min(1.0, d[2])))
    a_lo, a_hi = max(-math.pi / 2, alt0 - r), min(math.pi / 2, alt0 + r)
    widest = max(abs(a_lo), abs(a_hi))
    step = math.pi / half                              # a row's (and a column's) angle
    dz = 2 * math.pi / width
    pole = widest + 1e-12 >= math.pi / 2 or math.cos(widest) <= math.sin(r)
    if pole:
        boxes = [(a_lo, a_hi, -math.pi, math.pi, 16 * n)]
    else:
        w = math.asin(min(1.0, math.sin(r) / math.cos(widest)))
        az0 = math.atan2(d[1], d[0])
        # the rows and columns the box touches (continuous positions, pixel centres at
        # integers: row = half - 0.5 - (alt/pi + 0.5) half, col = (W-1)/2 - az'/dz)
        top = half - 0.5 - (a_hi / math.pi + 0.5) * half
        bot = half - 0.5 - (a_lo / math.pi + 0.5) * half
        rows = range(max(0, math.floor(top + 0.5)), min(half - 1, math.floor(bot + 0.5)) + 1)
        azr = az0 - math.radians(azimuth_deg)
        c_lo = (width - 1) / 2 - (azr + w) / dz
        c_hi = (width - 1) / 2 - (azr - w) / dz
        boxes = []
        for rr in rows:
            r_hi = ((half - rr) / half - 0.5) * math.pi          # the row's top edge
            r_lo = r_hi - step
            for cc in range(math.floor(c_lo + 0.5), math.floor(c_hi + 0.5) + 1):
                z_hi = ((width - 1) / 2 - cc + 0.5) * dz + math.radians(azimuth_deg)
                z_lo = z_hi - dz
                lo_a, hi_a = max(r_lo, a_lo), min(r_hi, a_hi)
                lo_z, hi_z = max(z_lo, az0 - w), min(z_hi, az0 + w)
                if hi_a > lo_a and hi_z > lo_z:
                    k = n
                    if across:
                        part = max(hi_a - lo_a, (hi_z - lo_z) * math.cos(alt0))
                        k = min(n, max(32, math.ceil(n * part / (2 * r))))
                    boxes.append((lo_a, hi_a, lo_z, hi_z, k))
    keys, weights = [], []
    for lo_a, hi_a, lo_z, hi_z, k in boxes:
        alt = lo_a + (np.arange(k) + 0.5) * (hi_a - lo_a) / k
        az = lo_z + (np.arange(k) + 0.5) * (hi_z - lo_z) / k
        A, Z = np.meshgrid(alt, az, indexing="ij")
        v = np.stack([np.cos(A) * np.cos(Z), np.cos(A) * np.sin(Z), np.sin(A)], -1)
        inside = v @ d >= math.cos(r)
        if hits is not None and inside.any():
            inside[inside] = hits(v[inside])
        if not inside.any():
            continue
        wgt = np.cos(A) * (hi_a - lo_a) / k * (hi_z - lo_z) / k
        rc = direction_cells(v[inside], width, half, azimuth_deg)
        rows_ = np.clip(np.floor(rc[:, 0] + 0.5).astype(int), 0, half - 1)
        cols_ = np.floor(rc[:, 1] + 0.5).astype(int) % width
        keys.append(rows_.astype(np.int64) * width + cols_)
        weights.append(wgt[inside])
    out: dict[tuple[int, int], float] = {}
    if keys:
        uk, inv = np.unique(np.concatenate(keys), return_inverse=True)
        sums = np.bincount(inv, weights=np.concatenate(weights))
        out = {(int(key // width), int(key % width)): float(x) for key, x in zip(uk, sums)}
    got = sum(out.values())
    want = cap_solid_angle(angle_deg) if hits is None else total
    if want is None:
        return out
    scale = want / got if got > 0 else 0.0
    return {key: x * scale for key, x in out.items()}


def _cells(d: np.ndarray, width: int, half: int, azimuth_deg: float) -> np.ndarray:
    """Each direction's cell of an eye's half, as row * width + col."""
    rc = direction_cells(d, width, half, azimuth_deg)
    rows = np.clip(np.floor(rc[:, 0] + 0.5).astype(int), 0, half - 1)
    cols = np.floor(rc[:, 1] + 0.5).astype(int) % width
    return rows.astype(np.int64) * width + cols


def _disc_cells(e: dict[str, Any], over: dict[tuple[int, int], float], width: int,
                half: int, azimuth_deg: float) -> dict[tuple[int, int], np.ndarray]:
    """A disc's radiance times solid angle per cell: the mean difference of the samples
    in the cell (none: the eye's mean) times the disc's exact share of it."""
    d = np.asarray(e["directions"], dtype=float)
    # a source darker than what it hides (a light group's dark sun): nothing
    diff = np.maximum(np.asarray(e["difference"], dtype=float), 0.0)
    keys = _cells(d, width, half, azimuth_deg)
    uk, inv = np.unique(keys, return_inverse=True)
    sums = np.stack([np.bincount(inv, weights=diff[:, i]) for i in range(3)], axis=1)
    counts = np.bincount(inv)
    means = {(int(k // width), int(k % width)): sums[j] / counts[j] for j, k in enumerate(uk)}
    mean_all = diff.mean(axis=0)
    return {rc: means.get(rc, mean_all) * om for rc, om in over.items()}


def cell_additions(samples: dict[str, Any], width: int, height: int,
                   azimuth_deg: float) -> dict[tuple[int, int], np.ndarray]:
    """(row, col) of a width x height over-under grid → the RGB radiance its cell adds:
    the mean difference of a source's samples in it (none: the eye's mean) times the
    source's share of the cell — a sun's or a spherical lamp's disc exactly
    (disc_overlaps), a flat or cylindrical lamp's by the directions that meet it
    (radpano.lamps.overlaps) — over the cell's solid angle, so no cell holds more than the
    source's own radiance."""
    half = height // 2
    omega_row = cell_solid_angles(width, half)
    adds: dict[tuple[int, int], np.ndarray] = {}

    def put(eye: str, cells: dict[tuple[int, int], np.ndarray]) -> None:
        base = 0 if eye == "left" else half
        for (r, c), v in cells.items():
            key = (base + r, c)
            adds[key] = adds.get(key, 0.0) + v / omega_row[r]

    for s in samples["suns"]:
        over = disc_overlaps(s["direction"], s["angle_deg"], width, half, azimuth_deg)
        for eye, e in s["eyes"].items():
            put(eye, _disc_cells(e, over, width, half, azimuth_deg))
    for s in samples.get("lamps", []):
        for eye, e in s["eyes"].items():
            if "disc" in e:
                over = disc_overlaps(e["disc"]["direction"], e["disc"]["angle_deg"],
                                     width, half, azimuth_deg)
            else:
                try:
                    # the total its samples hold (a flat lamp's exact solid angle; a
                    # cylinder's side dA cos θ / d²), the directions' count shares it
                    over = lamps_.overlaps(s["type"], s["fargs"], e["origin"], width, half,
                                           azimuth_deg, float(np.sum(e["omega"])))
                except lamps_.LampError as exc:
                    raise SunSplatError(str(exc)) from exc
            put(eye, _disc_cells(e, over, width, half, azimuth_deg))
    return adds


def stage_additions(samples: dict[str, Any], width: int, height: int, azimuth_deg: float,
                    factor: int, filter_cmd: str | None, reach_px: float,
                    env: Mapping[str, str]) -> dict[tuple[int, int], np.ndarray]:
    """What each pixel of a width x height stage adds: the output grid's cells (factor 1,
    no filter: A, B) or the factor-N grid's cells filtered by `filter_cmd` (C, D, E, F)
    on a strip of each eye's rows round the sun with `reach_px` output pixels (the
    filter's window) of margin, the two eyes' strips stacked as the picture stacks them."""
    if filter_cmd is None:
        return cell_additions(samples, width, height, azimuth_deg)
    wn, hn = width * factor, height * factor
    cells = cell_additions(samples, wn, hn, azimuth_deg)
    if not cells:
        return {}
    half_n, half = hn // 2, height // 2
    margin = (math.ceil(reach_px) + 2) * factor
    lo = {0: half_n, 1: half_n}
    hi = {0: -1, 1: -1}
    for r, _c in cells:
        eye, rin = divmod(r, half_n)
        lo[eye], hi[eye] = min(lo[eye], rin), max(hi[eye], rin)
    used = [e for e in (0, 1) if hi[e] >= 0]
    # each eye's strip: output rows [o0, o0 + n) of its half, the same n for both
    spans = {e: (max(0, (lo[e] - margin) // factor),
                 min(half, (hi[e] + margin) // factor + 1)) for e in used}
    n = max(b - a for a, b in spans.values())
    starts = {e: min(spans[e][0], half - n) for e in used}
    strip = np.zeros((2 * n * factor, wn, 3))
    for (r, c), v in cells.items():
        eye, rin = divmod(r, half_n)
        strip[eye * n * factor + rin - starts[eye] * factor, c] += v
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "sun.hdr", Path(tmp) / "sun_f.hdr"
        hdrio.write_with_pvalue(src, strip, env)
        p = subprocess.run(f"{filter_cmd} {src} > {dst}", shell=True, env=dict(env),
                           capture_output=True, text=True)
        if p.returncode != 0:
            raise SunSplatError(f"{filter_cmd} on the sun's strip failed ({p.returncode}): "
                                f"{radiance_error(p.stderr)}")
        info = hdrio.header_info(dst, env)
        f = hdrio.read_with_pvalue(dst, env) / info["exposure"]
    if f.shape[:2] != (2 * n, width):
        raise SunSplatError(f"the filtered sun strip is {f.shape[1]} x {f.shape[0]}, not "
                            f"{width} x {2 * n}")
    adds: dict[tuple[int, int], np.ndarray] = {}
    for eye in used:
        part = f[eye * n:(eye + 1) * n]
        for i, c in zip(*np.nonzero(np.abs(part).max(axis=2) > 0)):
            adds[(eye * half + starts[eye] + int(i), int(c))] = part[i, c]
    # A Gaussian that gathers (each output pixel's weights sum to one) does not spread a
    # point's flux exactly: the weights an input cell gets from the outputs sum to one
    # only on average over its phase (measured at 32²: -0.5 % for C, +21 % for E). The suns'
    # additions are scaled, eye by eye and channel by channel, to the cells' flux.
    want, got = flux(cells, wn, hn), flux(adds, width, height)
    for (r, c), v in adds.items():
        e = r // half
        adds[(r, c)] = v * np.divide(want[e], got[e], out=np.zeros(3), where=got[e] > 0)
    return adds


def write_additions(path: Path | str, adds: dict[tuple[int, int], np.ndarray],
                    note: str = "") -> None:
    """pixadd's list: `row col r g b` per pixel, in row order (written whole, renamed)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    lines = [f"# {note}"] if note else []
    lines += [f"{r} {c} {v[0]:.9g} {v[1]:.9g} {v[2]:.9g}"
              for (r, c), v in sorted(adds.items())]
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def flux(adds: dict[tuple[int, int], np.ndarray], width: int, height: int) -> np.ndarray:
    """Σ addition × pixel solid angle, per eye (2 x 3: the RGB flux per unit area)."""
    half = height // 2
    om = cell_solid_angles(width, half)
    out = np.zeros((2, 3))
    for (r, _c), v in adds.items():
        eye, rin = divmod(r, half)
        out[eye] += np.asarray(v) * om[rin]
    return out


def samples_flux(samples: dict[str, Any]) -> np.ndarray:
    """Σ difference (none below 0: what cell_additions adds) × solid angle of the traced
    samples, per eye (2 x 3)."""
    out = np.zeros((2, 3))
    for s in samples["suns"]:
        for i, eye in enumerate(("left", "right")):
            out[i] += np.maximum(np.asarray(s["eyes"][eye]["difference"]), 0.0).sum(
                axis=0) * s["omega_sr"]
    for s in samples.get("lamps", []):
        for i, eye in enumerate(("left", "right")):
            e = s["eyes"][eye]
            out[i] += (np.maximum(np.asarray(e["difference"]), 0.0)
                       * np.asarray(e["omega"])[:, None]).sum(axis=0)
    return out


def read_samples(path: Path | str) -> dict[str, Any]:
    return json.loads(Path(path).read_text())
