"""Light groups and lighting presets (issue 31): which sources each group holds, each
group's nominal colour, and each preset's factors on the groups' pictures.

Light is linear: in an RGB renderer the picture of a scene is the sum of each source
group's own picture (the same rays, every other group's sources dark), and a group's
picture scales channel by channel with its emission. So each group is rendered once at
its nominal output and colour, and a preset (each group's dimming 0-1 and colour) is
composed afterwards:  preset = sum_g dim_g * (rgb_g / nominal_rgb_g) (x) picture_g,
the colours at unit luminance (radpano.cct), so a colour change keeps the luminous output.

Contract:
- `scene_sources(scene, env)` expands the scene's own files (not its `luminaire:`) and
  returns their light sources (`light`, `glow`, `spotlight` materials), each with its
  kind: `sun` (a `source` under 10 degrees), `sky` (a sky pattern, or a larger `source`)
  or `electric`; an `illum` stops it (its light is the sky's and the sun's together).
- `resolve_groups(spec, scene, sources)`: the groups (config lighting.groups, else the
  scene.yaml's, else the defaults: one group per position of the scene's `luminaire:`,
  `luminaire1`...; the scene files' sources by kind, `electric`, `sky`, `sun`). Every
  source is in exactly one group; sources no declared group names form `others`.
- `resolve_presets(spec, groups)`: each preset's setting of every group (`nominal`, every
  group at its nominal output and colour, is always there); `factors(preset, groups)` the
  per-channel factors; `compose_command` the shell that composes a picture.
Every problem raises LightingError naming the key, the value and what is allowed.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from radpano import cct
from radpano.radscene import PlanError, Primitive, expand, parse

SOURCE_TYPES = ("light", "glow", "spotlight")
COLOUR_PATTERNS = ("colorfunc", "colordata", "colorpict", "colortext")
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")         # a preset (a folder)
GROUP_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")        # a group (its rules' names)
RESERVED_GROUPS = ("all",)
NOMINAL = "nominal"
# rtrace's -av (a constant ambient radiance where the ambient recursion stops) is light
# from no source: added once in the full render, it would be added again in every group's.
# Where the model pins a non-zero -av (a .rif's render=), the groups render with -av 0 and
# the constant is a component of its own, every source dark: presets dim it with `all` or
# by its name (never recolour it), and composed nominal = render still holds.
AMBIENT = "ambient_value"
SUN_MAX_DEG = 10.0
CCT_RANGE_K = (1000.0, 25000.0)


class LightingError(ValueError):
    """A lighting block (groups, presets) the workflow cannot use."""


@dataclass(frozen=True)
class Source:
    """A light source material in the scene's own files."""
    name: str
    type: str
    kind: str                                     # electric | sky | sun
    rgb: tuple[float, float, float]               # its emission as given
    patterned: bool                               # a colour pattern modifies it


@dataclass(frozen=True)
class Group:
    """A group of sources rendered together: luminaire positions (0-based) and source
    materials of the scene's files; its nominal colour at unit luminance (None: its
    sources differ in colour, so only dimming applies)."""
    name: str
    positions: tuple[int, ...]
    modifiers: tuple[str, ...]
    nominal_rgb: tuple[float, float, float] | None
    nominal_cct_k: float | None
    locus: str                                    # planck | daylight (a sky)
    ambient: bool = False                         # the model's constant ambient (-av)

    @property
    def recolourable(self) -> bool:
        return self.nominal_rgb is not None


@dataclass(frozen=True)
class Setting:
    """One group's setting in a preset: dimming and colour at unit luminance."""
    dim: float
    rgb: tuple[float, float, float] | None       # None: the group's nominal colour
    cct_k: float | None


# ---------------------------------------------------------------- the scene's sources
def _unit(rgb: Sequence[float]) -> tuple[float, float, float]:
    y = cct.luminance(rgb)
    return tuple(float(c) / y for c in rgb)  # type: ignore[return-value]


def classify(prims: list[Primitive], strict: bool = True) -> list[Source]:
    """The source materials of expanded primitives, in order of first definition; an
    `illum` stops it when `strict` (the light groups: its light is the sky's and the
    sun's together), and is passed over otherwise (what the suns conserved ask)."""
    by_name = {p.name: p for p in prims}
    distant: dict[str, float] = {}
    for p in prims:
        if p.type == "source" and len(p.fargs) >= 4:
            distant[p.modifier] = max(distant.get(p.modifier, 0.0), p.fargs[3])
    out: dict[str, Source] = {}
    for p in prims:
        if p.type == "illum" and strict:
            raise LightingError(
                f"lighting groups: the scene's illum '{p.name}' carries the sky's and the "
                "sun's light together, so no group can hold it (not supported yet)")
        if p.type not in SOURCE_TYPES or len(p.fargs) < 3 or p.name in out:
            continue
        if max(p.fargs[:3]) <= 0:
            continue                                      # already dark
        mod = by_name.get(p.modifier)
        sky_pattern = mod is not None and _is_sky(mod)
        if sky_pattern or distant.get(p.name, 0.0) >= SUN_MAX_DEG:
            kind = "sky"
        elif p.name in distant:
            kind = "sun"
        else:
            kind = "electric"
        out[p.name] = Source(p.name, p.type, kind, tuple(p.fargs[:3]),  # type: ignore[arg-type]
                             mod is not None and mod.type in COLOUR_PATTERNS)
    return list(out.values())


def _is_sky(p: Primitive) -> bool:
    from radpano.materials import is_sky
    return is_sky(p)


def scene_sources(files: Sequence[str], scene_dir: str, env: Mapping[str, str],
                  sky: str | None = None) -> list[Source]:
    """The light sources of a scene's own files (expanded by xform from its folder); with
    `sky` (a config sky's Radiance text, radpano.sky) those of the sky, first, in place of
    the model's distant sources."""
    return classify(scene_primitives(files, scene_dir, env, sky))


def scene_primitives(files: Sequence[str], scene_dir: str, env: Mapping[str, str],
                     sky: str | None = None) -> list[Primitive]:
    """A scene's own files expanded by xform from its folder and parsed; with `sky` (a
    config sky's Radiance text) the sky first, in place of the model's distant sources."""
    from radpano.sky import replace_model_sky

    try:
        prims = parse(expand(list(files), scene_dir, dict(env)), "xform output")
        if sky is not None:
            prims = [*parse(sky, "config sky"), *replace_model_sky(prims)[0]]
        return prims
    except PlanError as exc:
        raise LightingError(f"lighting groups: {exc}") from exc


# ---------------------------------------------------------------- groups
def _check_name(name: Any, where: str, pattern: re.Pattern = NAME) -> str:
    if not isinstance(name, str) or not pattern.match(name):
        what = ("letters, digits and _, starting with a letter" if pattern is GROUP_NAME
                else "letters, digits, _ and -, starting with a letter or digit")
        raise LightingError(f"{where}: name {name!r} must be {what}")
    return name


def _colour_of(srcs: list[Source]) -> tuple[float, float, float] | None:
    """The sources' common colour at unit luminance; None when they differ or a colour
    pattern modifies one."""
    if not srcs or any(s.patterned for s in srcs):
        return None
    first = _unit(srcs[0].rgb)
    for s in srcs[1:]:
        if any(abs(a - b) > 1e-4 * max(1.0, abs(a)) for a, b in zip(first, _unit(s.rgb))):
            return None
    return first


def _group(name: str, positions: Sequence[int], srcs: list[Source],
           lum_cct: float | None) -> Group:
    if positions and srcs:
        raise LightingError(f"lighting.groups.{name}: a group holds luminaire positions or "
                            "the scene's sources, not both")
    if positions:
        return Group(name, tuple(positions), (), cct.cct_to_rgb(lum_cct), lum_cct, "planck")
    locus = "daylight" if srcs and all(s.kind == "sky" for s in srcs) else "planck"
    return Group(name, (), tuple(s.name for s in srcs), _colour_of(srcs), None, locus)


def default_groups(n_positions: int, lum_cct: float | None,
                   sources: list[Source]) -> list[Group]:
    """One group per luminaire position (`luminaire1`...), the scene's sources by kind."""
    groups = [_group(f"luminaire{i + 1}", [i], [], lum_cct) for i in range(n_positions)]
    for kind in ("electric", "sky", "sun"):
        mine = [s for s in sources if s.kind == kind]
        if mine:
            groups.append(_group(kind, [], mine, None))
    return groups


def resolve_groups(spec: Mapping[str, Any] | None, n_positions: int, lum_cct: float | None,
                   sources: list[Source], where: str = "lighting.groups") -> list[Group]:
    """The groups `spec` declares (None: the defaults), every source in one group."""
    if spec is None:
        groups = default_groups(n_positions, lum_cct, sources)
    else:
        if not isinstance(spec, Mapping) or not spec:
            raise LightingError(f"{where}: must map group names to what each holds")
        by_name = {s.name: s for s in sources}
        taken_pos: dict[int, str] = {}
        taken_src: dict[str, str] = {}
        groups = []
        for name, what in spec.items():
            _check_name(name, where, GROUP_NAME)
            here = f"{where}.{name}"
            if name in RESERVED_GROUPS or name in ("others", AMBIENT):
                raise LightingError(f"{here}: '{name}' is reserved (presets' 'all'; "
                                    "'others': the sources no group names; "
                                    f"'{AMBIENT}': the model's constant -av)")
            if not isinstance(what, Mapping) or len(what) != 1:
                raise LightingError(f"{here}: give exactly one of luminaire (positions, "
                                    "1-based, or 'all'), modifiers (source names) or kind "
                                    "(electric | sky | sun)")
            (key, val), = what.items()
            positions: list[int] = []
            srcs: list[Source] = []
            if key == "luminaire":
                if n_positions == 0:
                    raise LightingError(f"{here}: the scene has no luminaire: entry")
                if val == "all":
                    positions = list(range(n_positions))
                elif (isinstance(val, list) and val and
                      all(isinstance(i, int) and not isinstance(i, bool) for i in val)):
                    bad = [i for i in val if not 1 <= i <= n_positions]
                    if bad:
                        raise LightingError(f"{here}.luminaire: position {bad[0]} is not "
                                            f"1..{n_positions} (the luminaire's positions)")
                    positions = [i - 1 for i in val]
                else:
                    raise LightingError(f"{here}.luminaire: {val!r} is neither 'all' nor "
                                        "a list of positions (1-based)")
            elif key == "modifiers":
                if not isinstance(val, list) or not val or not all(isinstance(m, str) for m in val):
                    raise LightingError(f"{here}.modifiers: {val!r} is not a list of names")
                missing = [m for m in val if m not in by_name]
                if missing:
                    have = ", ".join(by_name) or "none"
                    raise LightingError(f"{here}.modifiers: '{missing[0]}' is not a light "
                                        f"source of the scene's files (they have: {have})")
                srcs = [by_name[m] for m in val]
            elif key == "kind":
                if val not in ("electric", "sky", "sun"):
                    raise LightingError(f"{here}.kind: {val!r} is not electric, sky or sun")
                srcs = [s for s in sources if s.kind == val]
                if not srcs:
                    raise LightingError(f"{here}.kind: the scene's files have no {val} source")
            else:
                raise LightingError(f"{here}: unknown key '{key}' (luminaire, modifiers, kind)")
            for i in positions:
                if i in taken_pos:
                    raise LightingError(f"{here}: luminaire position {i + 1} is already in "
                                        f"group '{taken_pos[i]}'")
                taken_pos[i] = name
            for s in srcs:
                if s.name in taken_src:
                    raise LightingError(f"{here}: source '{s.name}' is already in group "
                                        f"'{taken_src[s.name]}'")
                taken_src[s.name] = name
            groups.append(_group(name, positions, srcs, lum_cct))
        rest_pos = [i for i in range(n_positions) if i not in taken_pos]
        rest_src = [s for s in sources if s.name not in taken_src]
        if rest_pos and rest_src:
            groups.append(Group("others", tuple(rest_pos), tuple(s.name for s in rest_src),
                                None, None, "planck"))
        elif rest_pos or rest_src:
            groups.append(_group("others", rest_pos, rest_src, lum_cct))
    if not groups:
        raise LightingError(f"{where}: the scene has no light source to group (no "
                            "luminaire: entry and no source in its files)")
    return groups


def ambient_value(av: Any) -> tuple[float, float, float] | None:
    """A pinned -av ("r g b", a list or None) as numbers; None when absent or zero."""
    if av is None:
        return None
    words = av.split() if isinstance(av, str) else list(av)
    try:
        rgb = tuple(float(w) for w in words)
    except (TypeError, ValueError) as exc:
        raise LightingError(f"-av {av!r} is not three numbers") from exc
    if len(rgb) != 3:
        raise LightingError(f"-av {av!r} is not three numbers")
    return rgb if any(rgb) else None  # type: ignore[return-value]


def group_options(opts: list[str], group: Group) -> list[str]:
    """A group's rtrace options from the plan's: -av 0 0 0 unless it is the ambient
    component (the constant is rendered once, there)."""
    if group.ambient:
        return list(opts)
    out = list(opts)
    for i, w in enumerate(out[:-3]):
        if w == "-av":
            out[i + 1:i + 4] = ["0", "0", "0"]
    return out


def dark_modifiers(group: Group, sources: list[Source]) -> list[str]:
    """The scene files' source materials that are dark in `group`'s render."""
    return [s.name for s in sources if s.name not in group.modifiers]


# ---------------------------------------------------------------- presets
def _number(v: Any, where: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or not lo <= v <= hi:
        raise LightingError(f"{where}: {v!r} is not a number in {lo:g}..{hi:g}")
    return float(v)


def _setting(val: Any, group: Group | None, where: str) -> dict[str, Any]:
    if not isinstance(val, Mapping):
        raise LightingError(f"{where}: must be {{dim: 0-1, cct_k: K}} or {{dim, rgb}}")
    unknown = set(val) - {"dim", "cct_k", "rgb"}
    if unknown:
        raise LightingError(f"{where}: unknown key '{sorted(unknown)[0]}' (dim, cct_k, rgb)")
    if "cct_k" in val and "rgb" in val:
        raise LightingError(f"{where}: give cct_k or rgb, not both")
    out: dict[str, Any] = {}
    if "dim" in val:
        out["dim"] = _number(val["dim"], f"{where}.dim", 0.0, 1.0)
    if "cct_k" in val:
        out["cct_k"] = _number(val["cct_k"], f"{where}.cct_k", *CCT_RANGE_K)
    if "rgb" in val:
        rgb = val["rgb"]
        if (not isinstance(rgb, list) or len(rgb) != 3 or
                any(isinstance(c, bool) or not isinstance(c, (int, float))
                    or not math.isfinite(c) or c < 0 for c in rgb) or cct.luminance(rgb) <= 0):
            raise LightingError(f"{where}.rgb: {rgb!r} is not three non-negative numbers "
                                "with a luminance above 0")
        out["rgb"] = _unit(rgb)
    if ("cct_k" in out or "rgb" in out) and group is not None and group.ambient:
        raise LightingError(f"{where}: '{group.name}' is the model's constant ambient "
                            "(-av): it can be dimmed, not recoloured")
    if ("cct_k" in out or "rgb" in out) and group is not None and not group.recolourable:
        raise LightingError(f"{where}: group '{group.name}' holds sources of different "
                            "colours (or a colour pattern): it can be dimmed, not recoloured")
    return out


def colour_of_cct(kelvin: float, locus: str) -> tuple[float, float, float]:
    """Unit-luminance Radiance RGB of a CCT on the group's locus."""
    try:
        return tuple(cct.cct_to_rgb(kelvin, locus=locus))  # type: ignore[call-arg,return-value]
    except TypeError:
        return tuple(cct.cct_to_rgb(kelvin))  # type: ignore[return-value]


def resolve_presets(spec: Mapping[str, Any] | None, groups: list[Group],
                    where: str = "lighting.presets",
                    skipped: list[str] | None = None) -> dict[str, dict[str, Setting]]:
    """Every preset's setting of every group, `nominal` first: `all` sets every group,
    a group's own entry then overrides it; a group not named stays nominal. A preset
    naming a group there is not is an error, or, given a `skipped` list (a sky sweep's
    other skies: an overcast sky has no sun), left out and said there."""
    by_name = {g.name: g for g in groups}
    nominal = {g.name: Setting(1.0, None, g.nominal_cct_k) for g in groups}
    out: dict[str, dict[str, Setting]] = {NOMINAL: nominal}
    for pname, entry in (spec or {}).items():
        _check_name(pname, where)
        here = f"{where}.{pname}"
        if pname == NOMINAL:
            raise LightingError(f"{here}: '{NOMINAL}' is every group at its nominal output "
                                "and colour, always there; give your preset another name")
        if not isinstance(entry, Mapping) or not entry:
            raise LightingError(f"{here}: must map group names (or 'all') to settings")
        unknown = [k for k in entry if k != "all" and k not in by_name]
        if unknown and skipped is not None:
            skipped.append(f"{here}: left out: this run has no group '{unknown[0]}' "
                           f"(groups: {', '.join(by_name)})")
            continue
        if unknown:
            raise LightingError(f"{here}: '{unknown[0]}' is not a group (groups: "
                                f"{', '.join(by_name)}; or 'all')")
        base = _setting(entry["all"], None, f"{here}.all") if "all" in entry else {}
        preset = {}
        for g in groups:
            s = dict(base)
            if g.ambient:                      # `all` dims the constant, never colours it
                s = {k: v for k, v in s.items() if k == "dim"}
            if ("cct_k" in s or "rgb" in s) and not g.recolourable:
                if g.name not in entry:
                    raise LightingError(f"{here}.all: group '{g.name}' holds sources of "
                                        "different colours: it can be dimmed, not recoloured")
            if g.name in entry:
                own = _setting(entry[g.name], g, f"{here}.{g.name}")
                if "cct_k" in own or "rgb" in own:
                    s.pop("cct_k", None)
                    s.pop("rgb", None)
                s.update(own)
            rgb = s.get("rgb")
            k = s.get("cct_k")
            if k is not None:
                try:
                    rgb = colour_of_cct(k, g.locus)
                except ValueError as exc:
                    raise LightingError(f"{here}.{g.name}: cct_k {k:g}: {exc}") from exc
                if min(rgb) < 0:
                    raise LightingError(
                        f"{here}.{g.name}: cct_k {k:g} K is outside Radiance's RGB gamut "
                        f"(its blue is {rgb[2]:.3f}: a blackbody below ~1940 K)")
            preset[g.name] = Setting(s.get("dim", 1.0), rgb,
                                     k if k is not None else (None if rgb else g.nominal_cct_k))
        out[pname] = preset
    return out


def factors(preset: Mapping[str, Setting], groups: list[Group]) -> dict[str, tuple[float, float, float]]:
    """Each group's per-channel factor on its picture: dim x colour / nominal colour."""
    out = {}
    for g in groups:
        s = preset[g.name]
        if s.rgb is None or g.nominal_rgb is None:
            out[g.name] = (s.dim, s.dim, s.dim)
        else:
            out[g.name] = tuple(s.dim * c / n if n > 0 else 0.0
                                for c, n in zip(s.rgb, g.nominal_rgb))  # type: ignore[assignment]
    return out


def is_nominal(preset: Mapping[str, Setting], groups: list[Group]) -> bool:
    """Whether a preset is the measured condition (every group at its nominal output)."""
    return all(f == (1.0, 1.0, 1.0) for f in factors(preset, groups).values())


def compose_command(tools: str, inputs: Sequence[tuple[str, Sequence[float]]]) -> str:
    """pcomb's weighted sum of the group pictures (each channel its factor), its header's
    dates made SOURCE_DATE_EPOCH's by hdrstack (one tile, pixels copied bit for bit)."""
    parts = " ".join(f"-c {r:.9g} {g:.9g} {b:.9g} {pic}" for pic, (r, g, b) in inputs)
    return f"pcomb {parts} | {tools}/hdrstack -"


def describe(groups: list[Group], presets: Mapping[str, Mapping[str, Setting]]) -> dict[str, Any]:
    """The groups and presets as JSON (the viewer's manifest and lighting/groups.json)."""
    return {
        "groups": [{"name": g.name, "positions": [i + 1 for i in g.positions],
                    "modifiers": list(g.modifiers), "nominal_rgb": g.nominal_rgb,
                    "nominal_cct_k": g.nominal_cct_k, "recolourable": g.recolourable,
                    "locus": g.locus, "ambient": g.ambient} for g in groups],
        "presets": {p: {g: {"dim": s.dim, "rgb": s.rgb, "cct_k": s.cct_k,
                            "factor": f}
                        for (g, s), f in zip(preset.items(), factors(preset, groups).values())}
                    for p, preset in presets.items()},
    }


# ---------------------------------------------------------------- a run's lighting
@dataclass(frozen=True)
class Lighting:
    """A run's light groups and presets (rules/common.smk's LIGHT)."""
    groups: list[Group]
    sources: list[Source]
    presets: dict[str, dict[str, Setting]]
    reference: str                  # the preset whose stage-T mapping the viewer keeps
    stages: list[str]               # the stages each group renders and each preset composes
    skipped: list[str] = field(default_factory=list)   # presets left out (lenient runs)

    def group(self, name: str) -> Group:
        return next(g for g in self.groups if g.name == name)


_SOURCES: dict[tuple[tuple[str, ...], str, str | None, bool], list[Source]] = {}
_PRIMS: dict[tuple[tuple[str, ...], str, str | None], list[Primitive]] = {}


def load_lighting(cfg: Mapping[str, Any], scene: Any, env: Mapping[str, str],
                  force: bool = False, sky: str | None = None,
                  lenient: bool = False) -> Lighting | None:
    """The run's lighting from config `lighting` (cfg) and the scene's own `lighting:`;
    None when no preset is asked for (nothing is rendered per group) unless `force`
    (a group's own run). The scene's sources are read once per process; `sky`: the
    config sky's text, whose sources replace the model's distant ones; `lenient` (a sky
    sweep's other skies): presets naming a group this sky lacks are left out
    (Lighting.skipped says which). A .rif that pins a non-zero -av adds the ambient
    component (AMBIENT)."""
    own = scene.lighting or {}
    presets_spec = cfg.get("presets") if cfg.get("presets") is not None else own.get("presets")
    if not presets_spec and not force:
        return None
    groups_spec = cfg.get("groups") if cfg.get("groups") is not None else own.get("groups")
    where = "lighting.groups" if cfg.get("groups") is not None else \
        f"scene '{scene.name}' lighting.groups"
    sources = sources_of(scene, env, sky)
    lum = scene.luminaire
    groups = resolve_groups(groups_spec, len(lum.positions) if lum else 0,
                            lum.cct_k if lum else None, sources, where)
    rif = getattr(scene, "rif", None)
    if rif is not None and ambient_value(rif.render.get("av")) is not None:
        groups.append(Group(AMBIENT, (), (), None, None, "planck", ambient=True))
    pwhere = "lighting.presets" if cfg.get("presets") is not None else \
        f"scene '{scene.name}' lighting.presets"
    skipped: list[str] | None = [] if lenient else None
    presets = resolve_presets(presets_spec, groups, pwhere, skipped)
    ref = cfg.get("reference_preset") or NOMINAL
    if ref not in presets:
        raise LightingError(f"lighting.reference_preset: '{ref}' is not a preset "
                            f"({', '.join(presets)})")
    return Lighting(groups, sources, presets, ref, list(cfg.get("stages") or []),
                    skipped or [])


_SAID: set[str] = set()


def first_time(line: str) -> bool:
    """Whether `line` is said for the first time in this process (the workflow reads its
    Snakefile once per module: a note a module makes is printed once)."""
    if line in _SAID:
        return False
    _SAID.add(line)
    return True


def sources_of(scene: Any, env: Mapping[str, str], sky: str | None = None,
               strict: bool = True) -> list[Source]:
    """scene_sources of a Scene, read once per process (the workflow asks for them while
    it is read: the light groups, strict, and the suns the renders hide, not: a model
    with mkillum's `illum` windows has suns as any other)."""
    key = (tuple(scene.files), scene.dir, sky, strict)
    if key not in _SOURCES:
        _SOURCES[key] = classify(primitives_of(scene, env, sky), strict)
    return _SOURCES[key]


def primitives_of(scene: Any, env: Mapping[str, str], sky: str | None = None) -> list[Primitive]:
    """scene_primitives of a Scene, expanded once per process (the sources and the small
    lamps the renders hide are both read from them)."""
    key = (tuple(scene.files), scene.dir, sky)
    if key not in _PRIMS:
        _PRIMS[key] = scene_primitives(scene.files, scene.dir, env, sky)
    return _PRIMS[key]


def darken(prims: list[Primitive], names: set[str] | None = None) -> list[Primitive]:
    """The primitives with the emission of the source materials named (None: every
    source material) set to 0 0 0: the same geometry (an unlit luminaire still occludes,
    and reflects nothing, as a light surface never does), no light."""
    out = []
    for p in prims:
        if p.type in SOURCE_TYPES and len(p.fargs) >= 3 and (names is None or p.name in names):
            p = Primitive(p.modifier, p.type, p.name, list(p.sargs), [0.0, 0.0, 0.0, *p.fargs[3:]])
        out.append(p)
    return out
