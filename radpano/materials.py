"""The material model: what a Radiance modifier does to light, reduced to what the plan needs.

Contract: `material_of(primitive)` gives a material, light or mixture primitive as a
`Material` (luminance-weighted diffuse and specular reflectance, transmittance, whether
rays continue in one direction or are sampled in a lobe, whether it makes virtual
sources, the kind of light); `mix` combines a mixture's two materials; `is_ies` and
`is_sky` recognise ies2rad's and the sky generators' patterns. Luminance uses Radiance's
default primaries (`LUM_W`). The type families say which Radiance
types are materials, lights, mixtures, patterns and textures.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

from radpano.radscene import Primitive

# Radiance's default primaries: luminance = these weights . (r, g, b)
LUM_W = (0.265105820, 0.670105820, 0.064788360)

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


def lum(rgb: Iterable[float]) -> float:
    """Luminance weight of the first three values (r, g, b) with Radiance's primaries."""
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
    medium: dict = field(default_factory=dict)   # mist: extinction, albedo, g, sources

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
    elif t == "mist":
        a = p.fargs
        ext = a[0:3] if len(a) >= 3 else [0.0, 0.0, 0.0]
        m.medium = {"extinction": [float(x) for x in ext],
                    "extinction_mean": sum(ext) / 3,
                    "albedo": [float(x) for x in a[3:6]] if len(a) >= 6 else None,
                    "eccentricity": float(a[6]) if len(a) >= 7 else None,
                    "sources": list(p.sargs)}
        m.note = "mist: participating medium"
    elif t == "antimatter":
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
    """gensky's / gendaylit's patterns (skyfunc, skybright, *sky.cal, perezlum.cal)."""
    return p.type in ("brightfunc", "colorfunc") and any(
        s.startswith("skyfunc") or s.startswith("skybright") or s.endswith("sky.cal")
        or s == "perezlum.cal" for s in p.sargs)

