"""Scene-driven simulation plan: the rtrace options a scene calls for, each with a reason.

The scene is expanded with `xform` (which runs its inline `!` commands), every primitive is
classified (light sources, materials, mixtures, patterns, textures, surfaces), and from that

- the enclosure's area-weighted diffuse reflectance rho (luminance-weighted RGB, Radiance's
  default primaries), which sets the number of ambient bounces, and
- the light sources' sizes as seen from the viewpoint and from a typical receiver,

the options are derived. Each option ends up with a value, a reason and a source:

  user     set in the config's rtrace block: always wins
  scene    set from what the scene contains
  off      switched off because the scene lacks the effect the option controls
  default  the base value (config), the scene does not decide it

Rules (rtrace semantics as in its manual):
- -dr/-dp: virtual light sources exist only for `mirror`, `prism1` and `prism2` materials.
  With none, -dr 0 and -dp is not passed; with some, -dr = min(number of such surfaces,
  base -dr) (a relay needs another mirror to relay to).
- -ss/-st: specular *sampling* (jittered rays in the highlight's lobe) happens only for
  rough specular reflection or transmission (plastic/metal/trans with specularity > 0 and
  roughness > 0, the anisotropic and data/BSDF types). Pure specular (roughness 0, mirror,
  glass, dielectric) is traced in its one direction whatever -st and -ss say. Without rough
  specular: -ss 0, -st 1 (never sample); with it: the base values.
- -lr: every reflected ray, ambient ones included, counts one level (rtrace -ab 3 -lr 2 drops
  the third bounce), so -lr = -ab + the longest chain of specular/transmitting surfaces, taken
  as their number, bounded by |base -lr|.
- -ds/-dj: an area source is subdivided for shadow testing until each piece's size over its
  distance is below -ds, so -ds only acts on a source whose angular size (largest extent /
  distance) exceeds -ds from the viewpoint or from a typical receiver (the enclosure's mean
  free path 4V/S away). Without such a source, -ds 0 (one shadow ray per source) and -dj 0.
- -ab: in an enclosure of mean reflectance rho the k-th interreflection carries rho^k of the
  source flux, so after n bounces the luminance left out is
      sum_{k>n} rho^k / sum_{k>=0} rho^k = rho^(n+1);
  n is the least bounce count with rho^(n+1) <= target_accuracy, capped at max_bounces
  (the reason then gives the fraction left out). A sky (glow with no direct-source radius)
  is seen by surfaces only through ambient rays: -ab >= 1. -av stays at its base value (0):
  the tail is reported, not guessed.
- The interreflection method (plan["lighting"], the -ap row): when n exceeds
  photon_map.min_bounces, every source is a local one (light, spotlight, IES) and
  specular reflection carries at most photon_map.max_specular of the enclosure's
  reflectance, a global photon map (mkpmap -apg) holds every bounce and rtrace gathers it
  once (-ab 1 -ap file bandwidth): nothing is left out but the density estimate's blur.
  Its photon count is photons_per_m2 x the enclosure's area (bounded by min/max_photons),
  so the radius of a density estimate, sqrt(bandwidth / (pi photons_per_m2)), is the same
  in every scene. Otherwise deep -ab n. A user's -ab (config rtrace.ab) is a method of its
  own: no photon map, the fraction it leaves out reported.
- -lr: every reflected ray, ambient ones included, counts one level, so -lr = -ab + the
  specular chain (below). -lw: with the ambient cache on (-aa > 0) an ambient ray's weight
  is its parent's times 0.5 (Radiance's average reflectance), so the n-th bounce has weight
  0.5^n and -lw must stay below it or that bounce is never traced: -lw = min(base,
  0.5^n / 10).
- Other options (-dt, -dc, -aa, -ar, -ad, -as, -lw, -av, ...) keep the base value.

Use: `python scripts/plan.py OUT.json --scene-dir D --files a.rad b.rad --extra lum.rad
--viewpoint X Y Z [--user ab=3 ...] [--base dt=.05 ...]`, or as the `plan` rule's script;
render rules read the options with `plan_options(path, photon_map_file)` (or, in a shell,
`python scripts/plan.py options results/<scene>/plan.json [results/<scene>/pmap/X.gpm]`).
"""

import argparse
import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

# Radiance's default primaries: luminance = these weights . (r, g, b)
LUM_W = (0.265105820, 0.670105820, 0.064788360)

SURFACES = {"polygon", "sphere", "bubble", "cone", "cup", "cylinder", "tube", "ring",
            "source", "instance", "mesh"}
LIGHTS = {"light", "glow", "illum", "spotlight"}
PURE_SPECULAR = {"mirror", "glass", "dielectric", "interface", "BRTDfunc"}
VIRTUAL = {"mirror", "prism1", "prism2"}
ROUGH_ALWAYS = {"BSDF", "aBSDF", "ashik2", "WGMDfunc"}
PLASTIC_LIKE = {"plastic", "metal", "plasfunc", "metfunc", "plasdata", "metdata"}
TRANS_LIKE = {"trans", "transfunc", "transdata"}
ANISO = {"plastic2", "metal2", "trans2"}
MATERIALS = (PLASTIC_LIKE | TRANS_LIKE | ANISO | PURE_SPECULAR | VIRTUAL | ROUGH_ALWAYS
             | {"antimatter", "mist"})
MIXTURES = {"mixfunc", "mixdata", "mixpict", "mixtext"}
PATTERNS = {"colorfunc", "brightfunc", "colordata", "brightdata", "colorpict", "colortext",
            "brighttext", "specfunc", "specdata", "specpict", "spectrum", "specfile"}
TEXTURES = {"texfunc", "texdata"}

# the order of the table and of the command line
ORDER = ["dt", "dc", "dj", "ds", "dr", "dp", "ss", "st", "ab", "aa", "ar", "ad", "as", "av",
         "lr", "lw", "ap"]
SCENE_DECIDED = {"dj", "ds", "dr", "dp", "ss", "st", "ab", "lr", "lw", "ap"}


class PlanError(RuntimeError):
    """The scene could not be expanded or parsed."""


# --- reading the scene ----------------------------------------------------------------------

@dataclass
class Primitive:
    modifier: str
    type: str
    name: str
    sargs: list[str]
    fargs: list[float]


def tokenize(text: str) -> list[tuple[str, int]]:
    """Words of a Radiance scene description with their line numbers; quotes group words."""
    out: list[tuple[str, int]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        i, n = 0, len(line)
        while i < n:
            c = line[i]
            if c.isspace():
                i += 1
            elif c in "\"'":
                j = line.find(c, i + 1)
                j = n if j < 0 else j
                out.append((line[i + 1:j], lineno))
                i = j + 1
            else:
                j = i
                while j < n and not line[j].isspace():
                    j += 1
                out.append((line[i:j], lineno))
                i = j
    return out


def parse(text: str, where: str = "scene") -> list[Primitive]:
    """Primitives of an expanded scene description (no `!` commands left).

    A `#` where a primitive may start comments out the rest of its line."""
    tok = tokenize(text)
    prims: list[Primitive] = []
    i = 0

    def count(k: int) -> int:
        try:
            return int(tok[k][0])
        except (IndexError, ValueError):
            line = tok[k][1] if k < len(tok) else "end"
            got = tok[k][0] if k < len(tok) else "end of input"
            raise PlanError(f"{where}: line {line}: expected an argument count, got '{got}'")

    while i < len(tok):
        word, line = tok[i]
        if word.startswith("#"):
            while i < len(tok) and tok[i][1] == line:
                i += 1
            continue
        if word.startswith("!"):
            raise PlanError(f"{where}: line {line}: inline command left unexpanded: {word}")
        if i + 2 >= len(tok):
            raise PlanError(f"{where}: line {line}: truncated primitive after '{word}'")
        mod, typ, name = word, tok[i + 1][0], tok[i + 2][0]
        i += 3
        if typ == "alias":                      # mod alias name [original]
            orig = tok[i][0] if i < len(tok) and tok[i][1] == tok[i - 1][1] else mod
            if orig != mod:
                i += 1
            prims.append(Primitive(mod, typ, name, [orig], []))
            continue
        ns = count(i)
        sargs = [t for t, _ in tok[i + 1:i + 1 + ns]]
        i += 1 + ns
        ni = count(i)
        i += 1 + ni
        nf = count(i)
        try:
            fargs = [float(t) for t, _ in tok[i + 1:i + 1 + nf]]
        except ValueError as exc:
            raise PlanError(f"{where}: line {line}: {typ} {name}: bad real argument: {exc}")
        if len(fargs) != nf:
            raise PlanError(f"{where}: line {line}: {typ} {name}: {nf} reals announced, "
                            f"{len(fargs)} found")
        i += 1 + nf
        prims.append(Primitive(mod, typ, name, sargs, fargs))
    return prims


def expand(files: Iterable[Path | str], cwd: Path | str, env: dict[str, str]) -> str:
    """The scene files through xform (inline commands run from `cwd`), concatenated."""
    files = [str(f) for f in files]
    p = subprocess.run(["xform", *files], cwd=cwd, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise PlanError(f"xform {' '.join(files)} (in {cwd}) failed ({p.returncode}): "
                        f"{p.stderr.strip()[:500]}")
    return p.stdout


# --- classification -------------------------------------------------------------------------

def lum(rgb: Iterable[float]) -> float:
    r, g, b = list(rgb)[:3]
    return LUM_W[0] * r + LUM_W[1] * g + LUM_W[2] * b


@dataclass
class Material:
    """What a surface's modifier does, reduced to what the plan needs."""
    name: str
    type: str
    rho_d: float = 0.0           # luminance-weighted diffuse reflectance
    rho_s: float = 0.0           # specular reflectance
    tau: float = 0.0             # transmittance (diffuse + specular)
    pure_specular: bool = False  # rays continue in one direction (mirror, glass, rough 0)
    rough_specular: bool = False # rays are sampled in a lobe (-ss/-st)
    virtual: bool = False        # mirror/prism: virtual light sources (-dr/-dp)
    light: str | None = None     # light, glow, illum, spotlight, IES (ies2rad), sky
    radiance: float = 0.0        # luminance-weighted radiance of a light
    glow_radius: float = 0.0
    patterns: list[str] = field(default_factory=list)
    textures: list[str] = field(default_factory=list)
    note: str = ""

    @property
    def specular(self) -> bool:
        return self.pure_specular or self.rough_specular


def _plastic_like(p: Primitive, m: Material) -> None:
    a = p.fargs + [0.0] * 5
    s, rough = a[3], a[4]
    y = lum(a[:3])
    m.rho_d = (1 - s) * y
    m.rho_s = s * (y if "met" in p.type else 1.0)
    m.rough_specular = s > 0 and rough > 0
    m.pure_specular = s > 0 and rough <= 0
    m.note = f"spec {s:g} rough {rough:g}"


def _trans_like(p: Primitive, m: Material) -> None:
    a = p.fargs + [0.0] * 7
    s, rough, t, ts = a[3], a[4], a[5], a[6]
    y = lum(a[:3])
    m.rho_d = (1 - s) * (1 - t) * y
    m.rho_s = s
    m.tau = (1 - s) * t * y
    spec = s > 0 or (t > 0 and ts > 0)
    m.rough_specular = spec and rough > 0
    m.pure_specular = spec and rough <= 0
    m.note = f"spec {s:g} rough {rough:g} trans {t:g} tspec {ts:g}"


def _aniso(p: Primitive, m: Material) -> None:
    a = p.fargs + [0.0] * 8
    s, ru, rv = a[3], a[4], a[5]
    y = lum(a[:3])
    t = a[6] if p.type == "trans2" else 0.0
    m.rho_d = (1 - s) * (1 - t) * y
    m.rho_s = s
    m.tau = (1 - s) * t * y
    m.rough_specular = s > 0 and (ru > 0 or rv > 0) or (t > 0 and (ru > 0 or rv > 0))
    m.pure_specular = s > 0 and not m.rough_specular
    m.note = f"spec {s:g} rough {ru:g} {rv:g}"


def material_of(p: Primitive) -> Material:
    """A material, light or mixture primitive as a Material (patterns are added later)."""
    m = Material(p.name, p.type)
    t = p.type
    if t in PLASTIC_LIKE:
        _plastic_like(p, m)
    elif t in TRANS_LIKE:
        _trans_like(p, m)
    elif t in ANISO:
        _aniso(p, m)
    elif t == "mirror":
        m.rho_s = lum(p.fargs) if len(p.fargs) >= 3 else 1.0
        m.pure_specular = m.virtual = True
    elif t in ("prism1", "prism2"):
        m.virtual = m.pure_specular = True
        m.tau = 1.0
    elif t == "glass":
        m.tau = lum(p.fargs) if len(p.fargs) >= 3 else 1.0
        m.rho_s = 0.08          # two uncoated faces at n = 1.52, normal incidence
        m.pure_specular = True
    elif t in ("dielectric", "interface"):
        n = p.fargs[3] if len(p.fargs) > 3 else 1.52
        m.rho_s = ((n - 1) / (n + 1)) ** 2
        m.tau = 1 - m.rho_s
        m.pure_specular = True
    elif t == "BRTDfunc":
        a = p.fargs + [0.0] * 9
        m.rho_d = lum(a[0:3])
        m.tau = lum(a[6:9])
        m.pure_specular = True
        m.note = "specular components are functions"
    elif t in ("BSDF", "aBSDF"):
        a = p.fargs
        m.rho_d = lum(a[0:3]) if len(a) >= 3 else 0.0
        m.rough_specular = True
        m.note = "data-driven BSDF: sampled (-ss)"
    elif t in ("ashik2", "WGMDfunc"):
        a = p.fargs + [0.0] * 8
        m.rho_d = lum(a[0:3])
        m.rho_s = lum(a[3:6])
        m.rough_specular = True
    elif t in LIGHTS:
        m.light = t
        m.radiance = lum(p.fargs) if len(p.fargs) >= 3 else 0.0
        if t == "glow":
            m.glow_radius = p.fargs[3] if len(p.fargs) > 3 else 0.0
    elif t in ("antimatter", "mist"):
        m.note = t
    return m


def mix(p: Primitive, a: Material | None, b: Material | None) -> Material:
    """A mixture: half of each (the mixing function is not evaluated); effects of both."""
    m = Material(p.name, p.type, note="mixture of " + " and ".join(p.sargs[:2]))
    parts = [x for x in (a, b) if x is not None]
    if not parts:
        return m
    k = 1.0 / 2
    m.rho_d = sum(x.rho_d for x in parts) * k
    m.rho_s = sum(x.rho_s for x in parts) * k
    m.tau = sum(x.tau for x in parts) * k
    for flag in ("pure_specular", "rough_specular", "virtual"):
        setattr(m, flag, any(getattr(x, flag) for x in parts))
    lights = [x for x in parts if x.light]
    if lights:
        m.light, m.radiance = lights[0].light, lights[0].radiance * k
    return m


def is_ies(p: Primitive) -> bool:
    """ies2rad's pattern: brightdata over a .dat file with a source.cal correction."""
    return p.type == "brightdata" and any(s.endswith(".dat") for s in p.sargs) and \
        "source.cal" in p.sargs


def is_sky(p: Primitive) -> bool:
    return p.type in ("brightfunc", "colorfunc") and any(
        s.startswith("skyfunc") or s.startswith("skybright") or s.endswith("sky.cal")
        or s == "perezlum.cal" for s in p.sargs)


# --- geometry -------------------------------------------------------------------------------

Vec = tuple[float, float, float]


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _norm(a: Vec) -> float:
    return math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@dataclass
class Shape:
    area: float                 # m²; 0 for distant sources and instances
    centre: Vec | None
    normal: Vec | None          # unit, polygons and rings only
    extent: float               # largest dimension, m (distant: angle in radians)
    points: list[Vec]           # for the bounding box
    distant: bool = False
    solid_angle: float = 0.0    # distant sources: sr


def shape_of(p: Primitive) -> Shape | None:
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


def _r(x: float) -> float:
    """Six significant digits, for the JSON."""
    return float(f"{x:.6g}")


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


# --- the analysis ---------------------------------------------------------------------------

@dataclass
class Analysis:
    counts: dict[str, int]
    materials: dict[str, dict[str, Any]]        # name -> summary (only the ones used)
    area: float
    rho: float                                  # area-weighted diffuse reflectance
    rho_total: float                            # diffuse + specular
    volume: float
    mean_free_path: float
    sources: list[dict[str, Any]]
    virtual_surfaces: list[str]
    rough_specular: list[str]
    pure_specular: list[str]
    specular_surfaces: int
    sky: bool
    notes: list[str]


def analyse(prims: list[Primitive], viewpoint: Vec) -> Analysis:
    """Classify every primitive and measure the enclosure and the sources."""
    mods: dict[str, Material | Primitive] = {}      # latest definition of each name
    counts: dict[str, int] = {}
    used: dict[str, Material] = {}
    notes: list[str] = []
    sources: list[dict[str, Any]] = []
    area = rho_a = rho_t = 0.0
    pts: list[Vec] = []
    virtual, rough, pure = set(), set(), set()
    nspec = 0
    sky = False

    def chain(name: str) -> tuple[list[str], list[str], bool, bool]:
        """Pattern and texture names above a modifier, and whether IES / sky."""
        pats, texs, ies, sk = [], [], False, False
        seen = 0
        while name != "void" and name in mods and seen < 100:
            q = mods[name]
            seen += 1
            if isinstance(q, Material):
                break
            if q.type in PATTERNS:
                pats.append(q.name)
                ies |= is_ies(q)
                sk |= is_sky(q)
            elif q.type in TEXTURES:
                texs.append(q.name)
            name = q.modifier
        return pats, texs, ies, sk

    def resolve(name: str) -> Material | None:
        q = mods.get(name)
        return q if isinstance(q, Material) else None

    for p in prims:
        t = p.type
        group = ("surface" if t in SURFACES else "light" if t in LIGHTS else
                 "material" if t in MATERIALS else "mixture" if t in MIXTURES else
                 "pattern" if t in PATTERNS else "texture" if t in TEXTURES else
                 "alias" if t == "alias" else "other")
        counts[f"{group}:{t}"] = counts.get(f"{group}:{t}", 0) + 1
        if group in ("light", "material", "mixture"):
            if group == "mixture":
                m = mix(p, resolve(p.sargs[0]) if p.sargs else None,
                        resolve(p.sargs[1]) if len(p.sargs) > 1 else None)
            else:
                m = material_of(p)
            pats, texs, ies, sk = chain(p.modifier)
            m.patterns, m.textures = pats, texs
            if m.light == "light" and ies:
                m.light = "IES (ies2rad)"
            if m.light == "glow" and sk:
                m.light = "sky (glow)"
            if pats and not m.light:
                m.note = (m.note + "; " if m.note else "") + \
                    f"patterned by {', '.join(pats)}: reflectance of its own colour (upper bound)"
            mods[p.name] = m
            continue
        if group in ("pattern", "texture"):
            mods[p.name] = p
            continue
        if t == "alias":
            q = mods.get(p.sargs[0])
            if q is not None:
                mods[p.name] = q
            continue
        if group != "surface":
            if counts[f"{group}:{t}"] == 1:
                notes.append(f"unknown primitive type '{t}' ({p.name}) ignored")
            continue
        m = resolve(p.modifier)
        if m is None:
            if p.modifier != "void":
                notes.append(f"{t} {p.name}: modifier '{p.modifier}' undefined before use")
            continue
        if t in ("instance", "mesh"):
            notes.append(f"{t} {p.name}: contents not analysed (frozen octree/mesh)")
            continue
        s = shape_of(p)
        if s is None:
            continue
        used[m.name] = m
        pts.extend(s.points)
        if m.light:
            d, omega, ang = seen_from(s, viewpoint)
            sources.append({"surface": f"{t} {p.name}", "kind": m.light, "material": m.name,
                            "area_m2": _r(s.area),
                            "extent_m": None if s.distant else _r(s.extent),
                            "distance_m": None if s.distant else _r(d),
                            "solid_angle_sr": _r(omega), "angular_size_rad": _r(ang),
                            "distant": s.distant, "radiance": _r(m.radiance),
                            "glow_radius": m.glow_radius})
            if m.light in ("glow", "sky (glow)") and m.glow_radius == 0:
                sky = True          # lights surfaces only through interreflection
            continue
        if m.type == "antimatter" or m.type == "mist" or s.distant:
            continue
        area += s.area
        rho_a += s.area * min(m.rho_d, 1.0)
        rho_t += s.area * min(m.rho_d + m.rho_s, 1.0)
        if m.virtual:
            virtual.add(f"{t} {p.name}")
        if m.rough_specular:
            rough.add(m.name)
        elif m.pure_specular:
            pure.add(m.name)
        if m.specular:
            nspec += 1
    if pts:
        lo = [min(q[k] for q in pts) for k in range(3)]
        hi = [max(q[k] for q in pts) for k in range(3)]
        volume = math.prod(max(hi[k] - lo[k], 0.0) for k in range(3))
    else:
        volume = 0.0
    mfp = 4 * volume / area if area > 0 else 0.0
    mats = {n: {"type": m.type, "rho_d": round(m.rho_d, 4), "rho_s": round(m.rho_s, 4),
                "tau": round(m.tau, 4),
                "effects": [e for e, on in (("pure specular", m.pure_specular),
                                            ("rough specular", m.rough_specular),
                                            ("virtual sources", m.virtual),
                                            ("transmitting", m.tau > 0)) if on],
                "patterns": m.patterns, "textures": m.textures, "light": m.light,
                "note": m.note} for n, m in sorted(used.items())}
    return Analysis(counts, mats, area, rho_a / area if area else 0.0,
                    rho_t / area if area else 0.0, volume, mfp, sources, sorted(virtual),
                    sorted(rough), sorted(pure), nspec, sky, notes)


# --- the plan -------------------------------------------------------------------------------

def rtrace_defaults(env: dict[str, str]) -> dict[str, Any]:
    """rtrace's own defaults (`rtrace -defaults`), for the options the plan knows."""
    p = subprocess.run(["rtrace", "-defaults"], env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise PlanError(f"rtrace -defaults failed: {p.stderr.strip()}")
    out: dict[str, Any] = {}
    for line in p.stdout.splitlines():
        w = line.split("#", 1)[0].split()
        if len(w) >= 2 and w[0].startswith("-") and w[0][1:] in ORDER:
            k = w[0][1:]
            vals = [float(x) for x in w[1:]]
            out[k] = (" ".join(f"{v:g}" for v in vals) if len(vals) > 1 else
                      int(vals[0]) if k in ("dr", "dp", "ab", "ar", "ad", "as", "lr")
                      else vals[0])
    return out


def bounces(rho: float, eps: float, max_bounces: int) -> tuple[int, float, bool]:
    """Least n >= 0 with rho^(n+1) <= eps, capped: (n, rho^(n+1), capped)."""
    if rho <= 0:
        return 0, 0.0, False
    if rho >= 1:
        return max_bounces, 1.0, True
    n = max(0, math.ceil(math.log(eps) / math.log(rho) - 1 - 1e-12))
    capped = n > max_bounces
    n = min(n, max_bounces)
    return n, rho ** (n + 1), capped


# The interreflection method's settings (config plan.photon_map); see the module's docstring.
PHOTON_MAP_DEFAULTS: dict[str, Any] = {
    "use": "auto",              # auto: the plan decides | off: never a photon map
    "min_bounces": 4,           # a photon map only when the target needs more -ab than this
    "max_specular": 0.2,        # ... and specular reflection is at most this share of rho
    "photons_per_m2": 40000,    # stored photons per m2 of enclosure surface
    "bandwidth": 50,            # photons per density estimate (rtrace -ap file bandwidth)
    "min_photons": 100000,
    "max_photons": 20000000,
    "predistribution": 0.02,    # mkpmap -apD (0.25, its default, overflows in the office)
}
LOCAL_SOURCES = {"light", "spotlight", "IES (ies2rad)"}
PMAP_TOKEN = "<pmap>"           # in the -ap value: the photon map of the octree traced
AVGREFL = 0.5                   # Radiance's ambient ray weight factor per level (-aa > 0)


def lw_for(ab: int) -> float:
    """The largest -lw, to three significant digits, that still traces ambient level ab:
    a tenth of that level's ray weight 0.5^ab, rounded down."""
    x = AVGREFL ** ab / 10
    e = math.floor(math.log10(x)) - 2
    return math.floor(x / 10 ** e) * 10 ** e if x > 0 else 0.0


def photon_count(area: float, pm: dict[str, Any]) -> int:
    """Photons for an enclosure: photons_per_m2 x area, within [min_photons, max_photons]."""
    n = round(float(pm["photons_per_m2"]) * area)
    return int(min(max(n, int(pm["min_photons"])), int(pm["max_photons"])))


def choose_lighting(a: "Analysis", needed: int, user: dict[str, Any],
                    pm: dict[str, Any]) -> tuple[str, str]:
    """("photon_map" | "ambient", why) for an enclosure that needs `needed` bounces."""
    local = [s for s in a.sources if s["kind"] in LOCAL_SOURCES and not s["distant"]]
    other = [s for s in a.sources if s not in local]
    spec = (a.rho_total - a.rho) / a.rho_total if a.rho_total > 0 else 0.0
    if "ab" in user:
        return "ambient", f"config rtrace.ab pins -ab {user['ab']}: no photon map"
    if pm["use"] == "off":
        return "ambient", "plan.photon_map.use: off"
    if needed <= int(pm["min_bounces"]):
        return "ambient", (f"{needed} bounce(s) reach the target: -ab {needed} is cheap "
                           f"(<= plan.photon_map.min_bounces {pm['min_bounces']})")
    if not local:
        return "ambient", "no local light source to emit photons from"
    if other:
        kinds = sorted({s["kind"] + (" (distant)" if s["distant"] else "") for s in other})
        return "ambient", (f"source(s) of kind {', '.join(kinds)}: mkpmap would need photon "
                           "ports; deep -ab instead")
    if spec > float(pm["max_specular"]):
        return "ambient", (f"specular reflection is {spec:.0%} of the enclosure's "
                           f"(> plan.photon_map.max_specular {pm['max_specular']:g}): "
                           "deep -ab traces it")
    return "photon_map", (f"{needed} bounces needed, {len(local)} local source(s), "
                          f"specular {spec:.0%} of the reflectance")


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "+" if v else "-"
    return f"{v:g}" if isinstance(v, float) else str(v)


def make_plan(a: Analysis, base: dict[str, Any], user: dict[str, Any],
              target_accuracy: float, max_bounces: int,
              photon_map: dict[str, Any] | None = None,
              lighting: dict[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """option -> {value, reason, source}; user settings win over everything.

    `lighting`, when given, is filled with the interreflection method (method, reason,
    bounces needed, light left out, and the photon map's settings when there is one)."""
    opts: dict[str, dict[str, Any]] = {}
    pm = {**PHOTON_MAP_DEFAULTS, **(photon_map or {})}
    lighting = {} if lighting is None else lighting

    def put(k: str, value: Any, reason: str, source: str) -> None:
        if k in user:
            opts[k] = {"value": user[k], "source": "user",
                       "reason": f"config rtrace.{k} (the plan says {_fmt(value)}: {reason})"}
        else:
            opts[k] = {"value": value, "reason": reason, "source": source}

    # ambient bounces first: -lr depends on them
    n, left, capped = bounces(a.rho, target_accuracy, max_bounces)
    why = (f"enclosure rho = {a.rho:.3f} (area-weighted diffuse, {a.area:.1f} m2): "
           f"rho^(n+1) = {left:.3g}")
    if capped:
        why += f" > target {target_accuracy:g}; capped at plan.max_bounces {max_bounces}"
    else:
        why += f" <= target {target_accuracy:g}"
    if a.sky and n < 1:
        n, why = 1, why + ("; a sky or glow with radius 0 lights surfaces only through "
                           "ambient rays: >= 1")
    needed = bounces(a.rho, target_accuracy, 10 ** 6)[0]
    method, method_why = choose_lighting(a, needed, user, pm)
    lighting.update({"method": method, "reason": method_why, "bounces_needed": needed})
    if method == "photon_map":
        photons = photon_count(a.area, pm)
        bw = int(pm["bandwidth"])
        radius = math.sqrt(bw * a.area / (math.pi * photons)) if a.area > 0 else 0.0
        lighting.update({"photons": photons, "bandwidth": bw, "gather_radius_m": _r(radius),
                         "predistribution": float(pm["predistribution"]), "left_out": 0.0})
        pwhy = (f"enclosure rho = {a.rho:.3f} needs {needed} bounces for "
                f"rho^(n+1) <= {target_accuracy:g}: a global photon map holds every bounce "
                f"({photons} photons over {a.area:.1f} m2, a density estimate of {bw} "
                f"photons spans {100 * radius:.1f} cm), gathered once")
        put("ab", 1, pwhy, "scene")
        put("ap", f"{PMAP_TOKEN} {bw}", f"{method_why}: global photon map "
            f"(mkpmap -apg, {photons} photons), bandwidth {bw}", "scene")
    else:
        put("ab", n, why + ("; " + method_why if method_why else ""), "scene")
    ab = int(opts["ab"]["value"])
    if method == "ambient":
        lighting["left_out"] = _r(a.rho ** (ab + 1)) if 0 < a.rho < 1 else \
            (1.0 if a.rho >= 1 else 0.0)

    big = []
    for s in a.sources:
        if s["distant"]:
            ang = s["angular_size_rad"]
        else:
            d = min(s["distance_m"], a.mean_free_path) if a.mean_free_path > 0 else \
                s["distance_m"]
            ang = s["extent_m"] / d if d > 0 else math.pi
        s["receiver_angle_rad"] = _r(ang)
        if s["kind"] in ("glow", "sky (glow)") and s["glow_radius"] <= 0:
            continue                     # not a direct source: never shadow-tested
        if ang > float(user.get("ds", base.get("ds", 0.2)) or 0.2):
            big.append(s)
    ds_thr = float(user.get("ds", base.get("ds", 0.2)) or 0.2)
    nsrc = sum(1 for s in a.sources
               if not (s["kind"] in ("glow", "sky (glow)") and s["glow_radius"] <= 0))
    if big:
        worst = max(big, key=lambda s: (s["receiver_angle_rad"], s["solid_angle_sr"]))
        why = (f"{len(big)} area source(s) subtend more than {ds_thr:g} rad "
               f"(largest {worst['surface']}: {worst['receiver_angle_rad']:.2f} rad, "
               f"{worst['solid_angle_sr']:.3g} sr from the viewpoint): subdivide them")
        put("ds", base.get("ds"), why, "scene")
        put("dj", base.get("dj"), why.replace("subdivide them", "jitter kept at base"),
            "default" if not base.get("dj") else "scene")
    else:
        why = (f"no source subtends more than {ds_thr:g} rad from the viewpoint or a "
               f"receiver {a.mean_free_path:.2f} m away (4V/S) ({nsrc} source surface(s)): "
               "one shadow ray per source")
        put("ds", 0, why, "off")
        put("dj", 0, why.replace("one shadow ray per source", "nothing to jitter"), "off")

    if a.virtual_surfaces:
        nv = len(a.virtual_surfaces)
        dr = min(nv, int(base.get("dr", 2)))
        put("dr", dr, f"{nv} mirror/prism surface(s) ({', '.join(a.virtual_surfaces[:3])}"
            f"{', ...' if nv > 3 else ''}) make virtual sources: {dr} relay(s)", "scene")
        put("dp", base.get("dp"), "virtual sources present: pretest density kept at base",
            "default")
    else:
        put("dr", 0, "no mirror or prism materials: no virtual light sources to relay", "off")
        put("dp", None, "no virtual sources: pretest density unused (not passed)", "off")

    if a.rough_specular:
        names = ", ".join(a.rough_specular[:4])
        put("ss", base.get("ss", 1.0), f"rough specular material(s) {names}: sample the "
            "highlight lobes", "scene")
        put("st", base.get("st", 0.15), f"rough specular material(s) {names}: threshold "
            "kept at base", "scene")
    else:
        extra = (f"; pure specular {', '.join(a.pure_specular[:4])} is traced regardless"
                 if a.pure_specular else "")
        put("ss", 0, "no rough specular or transmitting material: nothing to sample" + extra,
            "off")
        put("st", 1, "no rough specular or transmitting material: never sample" + extra,
            "off")

    cap = abs(int(base.get("lr", 10))) or 10
    chain = min(a.specular_surfaces, cap)
    if chain:
        why = (f"{a.specular_surfaces} specular/transmitting surface(s): chains of up to "
               f"{chain} (bounded by |base -lr| {cap}) + {ab} ambient level(s)")
        put("lr", ab + chain, why, "scene")
    else:
        put("lr", max(ab, 1), f"no specular or transmitting surfaces: {ab} ambient level(s) "
            "(each counts one level), nothing deeper", "scene")
    if "lr" in user and 0 < int(user["lr"]) < ab:
        opts["lr"]["reason"] += f"; WARNING: -lr {user['lr']} < -ab {ab} cuts bounces"

    lw_base = float(base.get("lw", 0.005))
    lw_need = lw_for(ab)
    if lw_base > lw_need:
        put("lw", float(f"{lw_need:.3g}"), f"-ab {ab}: the last ambient level's ray weight is "
            f"{AVGREFL:g}^{ab} = {AVGREFL ** ab:.3g}; base -lw {lw_base:g} would prune it: a "
            "tenth of that", "scene")
    else:
        put("lw", base.get("lw", lw_base), f"base -lw {lw_base:g} <= {AVGREFL:g}^{ab} / 10: "
            "every ambient level the plan asked for is traced", "default")
    if "lw" in user and float(user["lw"]) > AVGREFL ** ab:
        opts["lw"]["reason"] += (f"; WARNING: -lw {user['lw']} > {AVGREFL:g}^{ab}: "
                                 "the deepest ambient levels are never traced")

    for k in ORDER:
        if k in opts:
            continue
        if k in user:
            opts[k] = {"value": user[k], "source": "user", "reason": f"config rtrace.{k}"}
        elif k in base:
            opts[k] = {"value": base[k], "source": "default",
                       "reason": "base value: the scene does not decide it"}
    for k in user:                       # user options the plan does not know: passed as is
        if k not in opts:
            opts[k] = {"value": user[k], "source": "user", "reason": f"config rtrace.{k}"}
    return {k: opts[k] for k in [*ORDER, *sorted(set(opts) - set(ORDER))] if k in opts}


def table(options: dict[str, dict[str, Any]]) -> str:
    """The plan as a readable table: option, value, source, reason."""
    rows = [("option", "value", "source", "reason")]
    for k, o in options.items():
        rows.append((f"-{k}", "-" if o["value"] is None else _fmt(o["value"]), o["source"],
                     o["reason"]))
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    return "\n".join(f"{r[0]:<{w[0]}}  {r[1]:<{w[1]}}  {r[2]:<{w[2]}}  {r[3]}" for r in rows)


def uses_photon_map(path: Path | str) -> bool:
    """Whether a plan.json's lighting method is the photon map."""
    doc = json.loads(Path(path).read_text())
    return doc.get("lighting", {}).get("method") == "photon_map"


def plan_options(path: Path | str, pmap: Path | str | None = None) -> list[str]:
    """rtrace arguments from a plan.json, in the plan's order; null values are not passed.

    A plan with a photon map needs its file (the one built from the octree traced): it
    takes the place of <pmap> in -ap."""
    opts = json.loads(Path(path).read_text())["options"]
    out: list[str] = []
    for k, o in opts.items():
        v = o["value"]
        if v is None:
            continue
        if k == "ap" and PMAP_TOKEN in str(v):
            if pmap is None:
                raise ValueError(f"{path}: the plan uses a photon map (-ap {v}); "
                                 "no photon map file was given")
            out.extend(["-ap", *(str(pmap) if t == PMAP_TOKEN else t for t in str(v).split())])
            continue
        if isinstance(v, bool):              # Radiance's switches: u: false -> -u-
            out.append(f"-{k}{'+' if v else '-'}")
            continue
        out.append(f"-{k}")
        out.extend(str(v).split())
    return out


def build_plan(files: list[Path | str], scene_dir: Path | str, viewpoint: Vec,
               env: dict[str, str], base: dict[str, Any] | None = None,
               user: dict[str, Any] | None = None, target_accuracy: float = 0.05,
               max_bounces: int = 8, extra: list[Path | str] = (),
               mode: str = "auto", photon_map: dict[str, Any] | None = None) -> dict[str, Any]:
    """Expand, analyse and plan; the dict written to plan.json.

    files: scene files (relative to scene_dir or absolute); extra: generated files (the
    luminaires) added after them. base: values for options the scene does not decide or
    calls for (default: rtrace's own defaults); user: the config's rtrace block.
    mode "off": the plan is base + user, every option reported as such.
    photon_map: the config's plan.photon_map (PHOTON_MAP_DEFAULTS fill what it lacks)."""
    base = {**rtrace_defaults(env), **(base or {})}
    user = dict(user or {})
    text = expand([*(str(Path(e).resolve()) for e in extra), *files], scene_dir, env)
    prims = parse(text, "xform output")
    a = analyse(prims, tuple(float(x) for x in viewpoint))
    if mode == "off":
        options = {k: ({"value": user[k], "source": "user", "reason": f"config rtrace.{k}"}
                       if k in user else
                       {"value": base[k], "source": "default", "reason": "plan: off"})
                   for k in [*ORDER, *(k for k in user if k not in ORDER)]
                   if k in user or k in base}
        lighting = {"method": "ambient", "reason": "plan: off (the base -ab)"}
    else:
        lighting = {}
        options = make_plan(a, base, user, target_accuracy, max_bounces, photon_map, lighting)
    return {
        "mode": mode,
        "target_accuracy": target_accuracy,
        "max_bounces": max_bounces,
        "viewpoint": list(viewpoint),
        "lighting": lighting,
        "options": options,
        "analysis": {
            "primitives": len(prims),
            "counts": dict(sorted(a.counts.items())),
            "enclosure": {"area_m2": round(a.area, 4), "rho_diffuse": round(a.rho, 5),
                          "rho_total": round(a.rho_total, 5),
                          "bbox_volume_m3": round(a.volume, 4),
                          "mean_free_path_m": round(a.mean_free_path, 4)},
            "sources": a.sources,
            "virtual_source_surfaces": a.virtual_surfaces,
            "rough_specular_materials": a.rough_specular,
            "pure_specular_materials": a.pure_specular,
            "specular_or_transmitting_surfaces": a.specular_surfaces,
            "sky": a.sky,
            "materials": a.materials,
            "notes": a.notes,
        },
    }


def write_plan(plan: dict[str, Any], out: Path | str, log=None) -> None:
    """plan.json (written whole, then renamed) and the table on stderr and the log."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(plan, indent=2) + "\n")
    os.replace(tmp, out)
    e = plan["analysis"]["enclosure"]
    head = (f"radpano plan ({plan['mode']}): rho {e['rho_diffuse']:.3f} over "
            f"{e['area_m2']:.1f} m2, {len(plan['analysis']['sources'])} source surface(s), "
            f"target accuracy {plan['target_accuracy']:g}")
    lt = plan.get("lighting", {})
    head += f"\ninterreflection: {lt.get('method', 'ambient').replace('_', ' ')} ({lt.get('reason', '')})"
    if lt.get("method") == "photon_map":
        head += (f"; {lt['photons']} photons, bandwidth {lt['bandwidth']}; "
                 f"<pmap> is pmap/<octree>.gpm")
    elif "left_out" in lt:
        head += f"; light left out: {lt['left_out']:.3g}"
    text = head + "\n" + table(plan["options"]) + "\n"
    for n in plan["analysis"]["notes"]:
        text += f"note: {n}\n"
    print(text, file=sys.stderr, end="")
    if log is not None:
        print(text, file=log, end="")


def _kv(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for it in items:
        k, _, v = it.partition("=")
        try:
            out[k] = int(v)
        except ValueError:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["options"]:              # plan.py options PLAN.json [PMAP]: shell rules
        if len(argv) not in (2, 3):
            print("usage: plan.py options PLAN.json [PHOTON_MAP]", file=sys.stderr)
            return 2
        try:
            print(" ".join(plan_options(argv[1], argv[2] if len(argv) == 3 else None)))
        except (OSError, ValueError, KeyError) as exc:
            print(f"plan: {argv[1]}: {exc}", file=sys.stderr)
            return 1
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("out")
    ap.add_argument("--scene-dir", required=True)
    ap.add_argument("--files", nargs="+", required=True)
    ap.add_argument("--extra", nargs="*", default=[])
    ap.add_argument("--viewpoint", nargs=3, type=float, required=True)
    ap.add_argument("--user", nargs="*", default=[], help="rtrace settings that win: ab=3")
    ap.add_argument("--base", nargs="*", default=[], help="base values: dt=.05")
    ap.add_argument("--target-accuracy", type=float, default=0.05)
    ap.add_argument("--max-bounces", type=int, default=8)
    ap.add_argument("--mode", choices=["auto", "off"], default="auto")
    ap.add_argument("--photon-map", nargs="*", default=[],
                    help="photon map settings (config plan.photon_map): photons_per_m2=1e4")
    ns = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import radenv  # noqa: PLC0415
    env = radenv.radiance_env()
    try:
        plan = build_plan(ns.files, ns.scene_dir, tuple(ns.viewpoint), env, _kv(ns.base),
                          _kv(ns.user), ns.target_accuracy, ns.max_bounces, ns.extra, ns.mode,
                          _kv(ns.photon_map))
    except PlanError as exc:
        print(f"plan: {exc}", file=sys.stderr)
        return 1
    write_plan(plan, ns.out)
    return 0


def _rule(sm) -> None:
    p = sm.params
    with open(sm.log[0], "w") as log:
        try:
            plan = build_plan(p.files, p.scene_dir, tuple(p.viewpoint), dict(os.environ),
                              dict(p.base), dict(p.user), float(p.target_accuracy),
                              int(p.max_bounces), [sm.input.lum], p.mode,
                              dict(p.photon_map))
        except PlanError as exc:
            print(f"plan: {exc}", file=log)
            raise
        write_plan(plan, sm.output[0], log)


if "snakemake" in globals():
    _rule(snakemake)  # noqa: F821
elif __name__ == "__main__":
    sys.exit(main())
