"""Geometry of Radiance surfaces: area, centre, normal, size, and how big a source looks.

Contract: `shape_of(primitive)` gives a surface primitive's `Shape` (area in m², centre,
unit normal for flat ones, largest extent, the points that bound it; a distant `source`
has its angle and solid angle instead), or None for a type it does not measure
(instance, mesh); bad arguments raise `PlanError` naming the surface and its arguments.
`seen_from(shape, point)` gives a source's distance, solid angle and angular size from a
point. `SURFACES` are the Radiance surface types.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from radpano.radscene import PlanError, Primitive

SURFACES = {"polygon", "sphere", "bubble", "cone", "cup", "cylinder", "tube", "ring",
            "source", "instance", "mesh"}

Vec = tuple[float, float, float]


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _norm(a: Vec) -> float:
    return math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@dataclass
class Shape:
    """What the plan needs of a surface's shape."""
    area: float                 # m²; 0 for distant sources and instances
    centre: Vec | None
    normal: Vec | None          # unit, polygons and rings only
    extent: float               # largest dimension, m (distant: angle in radians)
    points: list[Vec]           # for the bounding box
    distant: bool = False
    solid_angle: float = 0.0    # distant sources: sr


def shape_of(p: Primitive) -> Shape | None:
    """The shape of a surface primitive, None for the types not measured."""
    a = p.fargs
    t = p.type
    try:
        if t == "polygon":
            v = [(a[i], a[i + 1], a[i + 2]) for i in range(0, len(a) - 2, 3)]
            nx = ny = nz = 0.0
            for i, p0 in enumerate(v):      # Newell's method
                p1 = v[(i + 1) % len(v)]
                nx += (p0[1] - p1[1]) * (p0[2] + p1[2])
                ny += (p0[2] - p1[2]) * (p0[0] + p1[0])
                nz += (p0[0] - p1[0]) * (p0[1] + p1[1])
            n2 = math.sqrt(nx * nx + ny * ny + nz * nz)
            c = tuple(sum(q[k] for q in v) / len(v) for k in range(3))
            ext = max(_norm(_sub(q, r)) for q in v for r in v)
            nrm = (nx / n2, ny / n2, nz / n2) if n2 > 0 else None
            return Shape(n2 / 2, c, nrm, ext, v)
        if t in ("sphere", "bubble"):
            c, r = (a[0], a[1], a[2]), abs(a[3])
            return Shape(4 * math.pi * r * r, c, None, 2 * r,
                         [_sub(c, (r, r, r)), _sub(c, (-r, -r, -r))])
        if t in ("cylinder", "tube"):
            p0, p1, r = (a[0], a[1], a[2]), (a[3], a[4], a[5]), abs(a[6])
            ln = _norm(_sub(p1, p0))
            c = tuple((p0[k] + p1[k]) / 2 for k in range(3))
            return Shape(2 * math.pi * r * ln, c, None, max(ln, 2 * r), [p0, p1])
        if t in ("cone", "cup"):
            p0, p1, r0, r1 = (a[0], a[1], a[2]), (a[3], a[4], a[5]), abs(a[6]), abs(a[7])
            ln = _norm(_sub(p1, p0))
            c = tuple((p0[k] + p1[k]) / 2 for k in range(3))
            slant = math.hypot(ln, r0 - r1)
            return Shape(math.pi * (r0 + r1) * slant, c, None, max(ln, 2 * max(r0, r1)),
                         [p0, p1])
        if t == "ring":
            c, d, r0, r1 = (a[0], a[1], a[2]), (a[3], a[4], a[5]), abs(a[6]), abs(a[7])
            nd = _norm(d)
            return Shape(math.pi * abs(r1 * r1 - r0 * r0), c,
                         (d[0] / nd, d[1] / nd, d[2] / nd) if nd else None,
                         2 * max(r0, r1), [c])
        if t == "source":
            ang = math.radians(a[3])
            return Shape(0.0, None, (a[0], a[1], a[2]), ang, [], distant=True,
                         solid_angle=2 * math.pi * (1 - math.cos(ang / 2)))
    except (IndexError, ZeroDivisionError, ValueError) as exc:
        raise PlanError(f"{t} {p.name}: bad arguments {a}: {exc}") from exc
    return None


def seen_from(s: Shape, vp: Vec) -> tuple[float, float, float]:
    """(distance m, solid angle sr, angular size rad) of a source shape from a point."""
    if s.distant:
        return math.inf, s.solid_angle, s.extent
    d = _norm(_sub(s.centre, vp))
    if d <= 0:
        return 0.0, 2 * math.pi, math.pi
    if s.normal is not None:
        cos = abs(_dot(s.normal, _sub(vp, s.centre))) / d
        omega = s.area * cos / (d * d)
    else:               # a round body: its projected area is about a quarter of its area
        omega = s.area / 4 / (d * d)
    return d, min(omega, 2 * math.pi), s.extent / d
