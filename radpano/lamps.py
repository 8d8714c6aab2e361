"""Small lamps conserved: a local light source smaller than a pixel holds its light in the
pixels it covers, as a sun does (radpano/sunsplat.py).

A lamp a pixel or less across (an LED, a far downlight, a bulb at the headset's size or
any lamp at a test's 32²) is met by a pixel's ray by chance: stage A holds its whole
luminance in one pixel or none, the oversampled stages a few rays' worth of it. Here, as
for the suns, the renders never see it and its light is added to the pixels by their
share of it, traced from each eye:

- `find_small(prims, viewpoint, max_rad)` (at the workflow's parse, rules/common.smk
  LAMPS): every `sphere`, `polygon`, `ring` or `cylinder` whose modifier is (through
  aliases) a `light` material with some emission and whose largest extent spans at most
  max_rad from the viewpoint. A spotlight, a glow or an `illum` is left as it is (an
  `illum` cannot stand for a spotlight's cone, and a glow is no shadow-ray source);
- `hide_surfaces(prims, keys)`: those surfaces only (not every surface of their
  material: a large luminous panel of the same material stays traced) given a copy of
  their material that is `illum` with a void alternate: a source for shadow rays (the
  scene is lit as before), passed through by every other ray;
- `eye_samples(lamp, origin, ...)`: the lamp as one eye sees it, from the origin eqrays
  gives the ray toward its centre (radpano.footprint.eye_ray_to): a sphere is a disc of
  half-angle asin(r/d) (sunsplat's disc, its exact share of each cell); a flat lamp
  (polygon, ring) a grid of points over its area, each the solid angle dA cos θ / d² it
  subtends, their total made the polygon's exact solid angle (Van Oosterom and
  Strackee's triangle formula; a ring: the difference of two 256-gons); a cylinder the
  grid over its side that faces the eye.

sunsplat traces the samples through both octrees, and adds each cell Σ solid angle ×
(visible − hidden) of the samples in it over the cell's solid angle.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np

from radpano.geometry import seen_from, shape_of
from radpano.radscene import Primitive

SHAPES = ("sphere", "polygon", "ring", "cylinder")
LEAST = 256                       # samples of a lamp per eye, at least
MAX_GRID = 250_000                # grid points over a flat lamp or a cylinder, at most
HIDDEN_SUFFIX = "__radpano_hidden"


class LampError(ValueError):
    """A lamp's geometry the samples cannot use."""


@dataclass(frozen=True)
class Lamp:
    """A light surface smaller than a pixel, as the workflow's parse found it."""
    key: str                      # surface_key: which primitive to hide
    surface: str                  # "type name"
    material: str                 # its light material (aliases followed)
    type: str
    fargs: tuple[float, ...]
    angle_rad: float              # its largest extent's angle from the viewpoint
    centre: tuple[float, float, float]

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "fargs": list(self.fargs), "centre": list(self.centre)}

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "Lamp":
        return Lamp(d["key"], d["surface"], d["material"], d["type"],
                    tuple(float(x) for x in d["fargs"]), float(d["angle_rad"]),
                    tuple(float(x) for x in d["centre"]))


def surface_key(p: Primitive) -> str:
    """A surface primitive's identity in the expanded scene: modifier, type, name and
    its real arguments (two identical surfaces are one key: both hidden alike)."""
    return " ".join([p.modifier, p.type, p.name, *(f"{x:.9g}" for x in p.fargs)])


def _resolve(defs: dict[str, Primitive], name: str) -> Primitive | None:
    """The material a modifier name stands for, aliases followed (at most 64)."""
    for _ in range(64):
        q = defs.get(name)
        if q is None or q.type != "alias":
            return q
        name = q.sargs[0] if q.sargs else q.modifier
    return None


def find_small(prims: Sequence[Primitive], viewpoint: Sequence[float],
               max_rad: float) -> list[Lamp]:
    """The light surfaces (SHAPES, of a `light` material with emission) whose largest
    extent spans at most max_rad seen from the viewpoint, in scene order; a viewpoint
    inside or on one keeps it traced."""
    if max_rad <= 0:
        return []
    vp = tuple(float(x) for x in viewpoint)
    defs: dict[str, Primitive] = {}
    out: list[Lamp] = []
    seen: set[str] = set()
    for p in prims:
        if p.type not in SHAPES and p.type not in ("source", "instance", "mesh", "cone",
                                                   "cup", "tube", "bubble"):
            defs[p.name] = p
            continue
        if p.type not in SHAPES:
            continue
        m = _resolve(defs, p.modifier)
        if m is None or m.type != "light" or len(m.fargs) < 3 or max(m.fargs[:3]) <= 0:
            continue
        s = shape_of(p)
        if s is None or s.centre is None:
            continue
        d, _omega, ang = seen_from(s, vp)
        if d <= s.extent or ang > max_rad:
            continue
        key = surface_key(p)
        if key in seen:
            continue
        seen.add(key)
        out.append(Lamp(key, f"{p.type} {p.name}", m.name, p.type, tuple(p.fargs),
                        float(ang), tuple(float(x) for x in s.centre)))
    return out


def hide_surfaces(prims: Sequence[Primitive], keys: set[str]) -> list[Primitive]:
    """The primitives with each surface whose key is in `keys` given a hidden copy of its
    light material (`illum`, void alternate, the same emission and modifier: a source for
    shadow rays only), defined right after every definition of that material so each
    surface takes the copy of the definition it would have taken."""
    if not keys:
        return list(prims)
    defs: dict[str, Primitive] = {}
    needed: set[str] = set()
    for p in prims:
        if p.type in SHAPES and surface_key(p) in keys:
            m = _resolve(defs, p.modifier)
            if m is not None and m.type == "light":
                needed.add(m.name)
        elif p.type not in SHAPES:
            defs[p.name] = p
    defs = {}
    out: list[Primitive] = []
    for p in prims:
        if p.type in SHAPES and surface_key(p) in keys:
            m = _resolve(defs, p.modifier)
            if m is not None and m.type == "light":
                p = Primitive(m.name + HIDDEN_SUFFIX, p.type, p.name, list(p.sargs),
                              list(p.fargs))
            out.append(p)
            continue
        out.append(p)
        if p.type not in SHAPES:
            defs[p.name] = p
            if p.type == "light" and p.name in needed:
                out.append(Primitive(p.modifier, "illum", p.name + HIDDEN_SUFFIX, ["void"],
                                     list(p.fargs[:3])))
    return out


# ---------------------------------------------------------------- solid angles
def triangle_solid_angle(o: np.ndarray, a: np.ndarray, b: np.ndarray,
                         c: np.ndarray) -> np.ndarray:
    """The signed solid angle of triangles (a, b, c) seen from o (Van Oosterom and
    Strackee 1983), positive where a→b→c turns counter-clockwise seen from o."""
    ra, rb, rc = a - o, b - o, c - o
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (ra, rb, rc))
    num = np.einsum("...i,...i", ra, np.cross(rb, rc))
    den = (la * lb * lc + np.einsum("...i,...i", ra, rb) * lc
           + np.einsum("...i,...i", ra, rc) * lb + np.einsum("...i,...i", rb, rc) * la)
    return 2 * np.arctan2(num, den)


def polygon_solid_angle(o: Sequence[float], vertices: np.ndarray) -> float:
    """The solid angle of a planar polygon (any simple one: its fan's signed triangles)
    seen from o (sr, either side)."""
    v = np.asarray(vertices, dtype=float)
    o_ = np.asarray(o, dtype=float)
    if len(v) < 3:
        return 0.0
    a = np.broadcast_to(v[0], (len(v) - 2, 3))
    return float(abs(triangle_solid_angle(o_, a, v[1:-1], v[2:]).sum()))


def _circle(c: np.ndarray, u: np.ndarray, w: np.ndarray, r: float, n: int = 256) -> np.ndarray:
    """An n-gon of the circle's area (its radius raised by √(2π / (n sin(2π/n))))."""
    t = 2 * math.pi * np.arange(n) / n
    r = r * math.sqrt(2 * math.pi / (n * math.sin(2 * math.pi / n)))
    return c + r * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * w)


def _newell(v: np.ndarray) -> tuple[np.ndarray, float]:
    """A planar polygon's unit normal (Newell's method: the vertices' order sets its side)
    and its area; a zero normal for a polygon of no area."""
    p0, p1 = v, np.roll(v, -1, axis=0)
    n = np.array([((p0[:, 1] - p1[:, 1]) * (p0[:, 2] + p1[:, 2])).sum(),
                  ((p0[:, 2] - p1[:, 2]) * (p0[:, 0] + p1[:, 0])).sum(),
                  ((p0[:, 0] - p1[:, 0]) * (p0[:, 1] + p1[:, 1])).sum()])
    length = float(np.linalg.norm(n))
    return (n / length if length > 0 else n), length / 2


def _basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def _polygon_area(px: np.ndarray, py: np.ndarray) -> float:
    """The area of a polygon in its plane's coordinates (the shoelace formula)."""
    return 0.5 * abs(float(np.dot(px, np.roll(py, -1)) - np.dot(py, np.roll(px, -1))))


def _inside_polygon(x: np.ndarray, y: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Even-odd test of points (x, y) against the polygon (px, py)."""
    inside = np.zeros(x.shape, dtype=bool)
    j = len(px) - 1
    for i in range(len(px)):
        yi, yj, xi, xj = py[i], py[j], px[i], px[j]
        cross = (yi > y) != (yj > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = (xj - xi) * (y - yi) / (yj - yi) + xi
        inside ^= cross & (x < xc)
        j = i
    return inside


def _grid_count(omega: float, finest_width: int, least: int, per_cell: int = 16) -> int:
    cell = (2 * math.pi / finest_width) ** 2 if finest_width else math.inf
    return max(least, math.ceil(per_cell * omega / cell)) if math.isfinite(cell) else least


def _flat_samples(o: np.ndarray, centre: np.ndarray, normal: np.ndarray,
                  inside, extent: float, area: float, omega: float, finest_width: int,
                  least: int) -> tuple[np.ndarray, np.ndarray]:
    """A grid over a flat lamp's square of side `extent` round its centre, the points
    `inside` keeps, each weighted dA |cos θ| / d², scaled to `omega`."""
    n = _grid_count(omega, finest_width, least)
    fill = max(area / (extent * extent), 1e-6)
    k = int(min(math.ceil(math.sqrt(n / fill)), math.sqrt(MAX_GRID)))
    u, w = _basis(normal)
    g = ((np.arange(k) + 0.5) / k - 0.5) * extent
    a, b = np.meshgrid(g, g, indexing="ij")
    a, b = a.ravel(), b.ravel()
    keep = inside(a, b)
    if not keep.any():
        raise LampError(f"no grid point of {k} x {k} falls on the lamp")
    pts = centre + a[keep, None] * u + b[keep, None] * w
    rel = pts - o
    dist = np.linalg.norm(rel, axis=1)
    dirs = rel / dist[:, None]
    wgt = (extent / k) ** 2 * np.abs(dirs @ normal) / dist ** 2
    total = wgt.sum()
    return dirs, (wgt * (omega / total) if total > 0 else wgt)


def eye_samples(lamp: Lamp, origin: Sequence[float], finest_width: int = 0,
                least: int = LEAST) -> dict[str, Any]:
    """The lamp as an eye at `origin` sees it: {"directions" (N, 3), "omega" (N,) the
    solid angle each stands for} and, for a sphere, "disc": its direction and full
    angle (deg) for sunsplat.disc_overlaps. At least `least` samples, 16 per cell of a
    render finest_width wide."""
    from radpano.sunsplat import cap_solid_angle, disc_directions, sample_count
    o = np.asarray(origin, dtype=float)
    a = np.asarray(lamp.fargs, dtype=float)
    where = f"lamp {lamp.surface}"
    if lamp.type == "sphere":
        c, r = a[:3], abs(a[3])
        v = c - o
        dist = float(np.linalg.norm(v))
        if dist <= r:
            raise LampError(f"{where}: the eye at {o.tolist()} is inside it")
        ang = 2 * math.degrees(math.asin(r / dist))
        k = sample_count(ang, finest_width, least) if finest_width else \
            math.ceil(math.sqrt(least)) ** 2
        dirs = disc_directions(v / dist, ang, k)
        return {"directions": dirs, "omega": np.full(k, cap_solid_angle(ang) / k),
                "disc": {"direction": (v / dist).tolist(), "angle_deg": ang}}
    if lamp.type == "polygon":
        v = a.reshape(-1, 3)
        nrm, area = _newell(v)
        if area <= 0:
            raise LampError(f"{where}: a polygon of no area")
        c = v.mean(axis=0)
        u, w = _basis(nrm)
        px, py = (v - c) @ u, (v - c) @ w
        extent = 2 * float(np.max(np.hypot(px, py))) * 1.0001
        omega = polygon_solid_angle(o, v)
        dirs, wgt = _flat_samples(o, c, nrm, lambda x, y: _inside_polygon(x, y, px, py),
                                  extent, area, omega, finest_width, least)
        return {"directions": dirs, "omega": wgt}
    if lamp.type == "ring":
        c, dn, r0, r1 = a[:3], a[3:6], abs(a[6]), abs(a[7])
        r0, r1 = min(r0, r1), max(r0, r1)
        nl = float(np.linalg.norm(dn))
        if nl <= 0 or r1 <= 0:
            raise LampError(f"{where}: a ring with no normal or no radius")
        nrm = dn / nl
        u, w = _basis(nrm)
        omega = polygon_solid_angle(o, _circle(c, u, w, r1))
        if r0 > 0:
            omega -= polygon_solid_angle(o, _circle(c, u, w, r0))
        area = math.pi * (r1 * r1 - r0 * r0)
        dirs, wgt = _flat_samples(o, c, nrm,
                                  lambda x, y: (np.hypot(x, y) <= r1) & (np.hypot(x, y) >= r0),
                                  2 * r1 * 1.0001, area, omega, finest_width, least)
        return {"directions": dirs, "omega": wgt}
    if lamp.type == "cylinder":
        p0, p1, r = a[:3], a[3:6], abs(a[6])
        axis = p1 - p0
        length = float(np.linalg.norm(axis))
        if length <= 0 or r <= 0:
            raise LampError(f"{where}: a cylinder of no length or radius")
        ax = axis / length
        u, w = _basis(ax)
        dist0 = float(np.linalg.norm((p0 + p1) / 2 - o))
        omega = 2 * r * length / dist0 ** 2                 # its silhouette, about
        n = _grid_count(omega, finest_width, least) * 2      # half its side faces the eye
        kp = max(128, int(math.ceil(math.sqrt(n * math.pi * r / length))))
        ka = max(4, int(math.ceil(n / kp)))
        while ka * kp > MAX_GRID:
            ka, kp = max(4, ka // 2), max(128, kp // 2)
        t = (np.arange(ka) + 0.5) / ka * length
        ph = 2 * math.pi * (np.arange(kp) + 0.5) / kp
        T, PH = np.meshgrid(t, ph, indexing="ij")
        nrm = np.cos(PH.ravel())[:, None] * u + np.sin(PH.ravel())[:, None] * w
        pts = p0 + T.ravel()[:, None] * ax + r * nrm
        rel = pts - o
        dist = np.linalg.norm(rel, axis=1)
        dirs = rel / dist[:, None]
        cos = -np.einsum("ij,ij->i", dirs, nrm)
        keep = cos > 0
        wgt = (length / ka) * (2 * math.pi * r / kp) * cos[keep] / dist[keep] ** 2
        return {"directions": dirs[keep], "omega": wgt}
    raise LampError(f"{where}: type {lamp.type} is not one of {', '.join(SHAPES)}")


# ---------------------------------------------------------------- each cell's share
def _plane_hits(o: np.ndarray, v: np.ndarray, c: np.ndarray, nrm: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Where rays o + t v meet the plane through c of normal nrm (points relative to c),
    and whether they do ahead (t > 0)."""
    den = v @ nrm
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((c - o) @ nrm) / den
    ahead = np.isfinite(t) & (t > 0)
    return o + np.where(ahead, t, 0.0)[:, None] * v - c, ahead


def overlaps(lamp_type: str, fargs: Sequence[float], origin: Sequence[float], width: int,
             half: int, azimuth_deg: float, total: float | None = None,
             n: int | None = None) -> dict[tuple[int, int], float]:
    """(row in the half, col) → the solid angle of a polygon, ring or cylinder lamp seen
    from `origin` inside that cell of a width x (2 half) grid: sunsplat.disc_overlaps over
    the cap that bounds the lamp, counting the directions whose ray from origin meets it
    (each cell's own grid, its share of n across the bounding cap: the cells' edges exact,
    the lamp's sampled; n by default 192 across the lamp's narrowest width, 48 to 768); the
    total made `total` (None: a flat lamp's exact solid angle, a cylinder's as counted)."""
    from radpano.sunsplat import disc_overlaps
    o = np.asarray(origin, dtype=float)
    a = np.asarray(fargs, dtype=float)
    if lamp_type == "polygon":
        v = a.reshape(-1, 3)
        c = v.mean(axis=0)
        nrm, _area = _newell(v)
        u, w = _basis(nrm)
        px, py = (v - c) @ u, (v - c) @ w
        reach = float(np.max(np.linalg.norm(v - c, axis=1)))
        narrow = _polygon_area(px, py) / reach            # its mean width, about
        exact: float | None = polygon_solid_angle(o, v)

        def hits(d: np.ndarray) -> np.ndarray:
            q, ahead = _plane_hits(o, d, c, nrm)
            return ahead & _inside_polygon(q @ u, q @ w, px, py)
    elif lamp_type == "ring":
        c, r0, r1 = a[:3], min(abs(a[6]), abs(a[7])), max(abs(a[6]), abs(a[7]))
        nrm = a[3:6] / np.linalg.norm(a[3:6])
        u, w = _basis(nrm)
        reach, narrow = r1, r1 - r0
        exact = polygon_solid_angle(o, _circle(c, u, w, r1))
        if r0 > 0:
            exact -= polygon_solid_angle(o, _circle(c, u, w, r0))

        def hits(d: np.ndarray) -> np.ndarray:
            q, ahead = _plane_hits(o, d, c, nrm)
            rr = np.linalg.norm(q, axis=1)
            return ahead & (rr <= r1) & (rr >= r0)
    elif lamp_type == "cylinder":
        p0, p1, r = a[:3], a[3:6], abs(a[6])
        length = float(np.linalg.norm(p1 - p0))
        ax = (p1 - p0) / length
        c = (p0 + p1) / 2
        reach, narrow = math.hypot(length / 2, r), min(2 * r, length)
        exact = None

        def hits(d: np.ndarray) -> np.ndarray:
            # |(o + t d - p0) x ax| = r, 0 <= (o + t d - p0) . ax <= length, t > 0
            m = o - p0
            dp = d - np.outer(d @ ax, ax)
            mp = m - (m @ ax) * ax
            qa = np.einsum("ij,ij->i", dp, dp)
            qb = 2 * dp @ mp
            qc = mp @ mp - r * r
            disc = qb * qb - 4 * qa * qc
            ok = (disc >= 0) & (qa > 0)
            sq = np.sqrt(np.where(ok, disc, 0.0))
            out = np.zeros(len(d), dtype=bool)
            for sign in (-1.0, 1.0):
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (-qb + sign * sq) / (2 * qa)
                h = (m @ ax) + t * (d @ ax)
                out |= ok & (t > 0) & (h >= 0) & (h <= length)
            return out
    else:
        raise LampError(f"lamp overlaps: type {lamp_type} is not polygon, ring or cylinder")
    to = c - o
    dist = float(np.linalg.norm(to))
    if dist <= reach:
        raise LampError(f"lamp {lamp_type} at {c.tolist()}: the eye at {o.tolist()} is "
                        "within its reach")
    ang = 2 * math.degrees(math.asin(reach / dist)) * 1.01
    if n is None:
        n = int(min(768, max(48, math.ceil(192 * 2 * reach / max(narrow, 1e-12)))))
    return disc_overlaps(to / dist, ang, width, half, azimuth_deg, n, hits,
                         exact if total is None else total, across=True)
