"""Radiance's `rad` input files (.rif), read without running `rad`.

Contract: `load_rif(path)` reads a .rif into a `Rif`: the scene files in the order `rad`
gives them to oconv (materials, then scene, then illum; mkillum is not run, so an illum
file's surfaces are traced as the materials they are), the zone, the chosen view (the
first `view=`, or the one named) as a viewpoint and a forward direction, the `render=`
options as rtrace options pinned by the model, the quality variables the plan reads, and
notes on everything it ignored. A variable `rad` does not know, a malformed value, a view
with no viewpoint or a file that does not exist raises `RifError` naming the file, the
line and the word.

Variable names follow rad's matching: a name is recognised by its first letters (three,
or two for view, UP, ZONE, ZFILE, PCMAP, PGMAP, pfilt), and it must be a prefix of the
full name. Variables that take several values (materials, scene, illum, objects, render,
oconv, mkillum, mkpmap, pfilt, rpict, rvu) collect every line; the others keep the last.
Standard view names (X, x, Y, ..., Xy, xYz; an optional view type letter) are placed as
rad places them: from the zone's centre, 0.45 of its size toward that side (2 sizes for
an exterior zone), looking at the centre.
"""
from __future__ import annotations

import math
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

# (full name, letters that identify it, several values)
VARIABLES: list[tuple[str, int, bool]] = [
    ("AMBFILE", 3, False), ("DETAIL", 3, False), ("EXPOSURE", 3, False),
    ("EYESEP", 3, False), ("illum", 3, True), ("INDIRECT", 3, False),
    ("materials", 3, True), ("mkillum", 3, True), ("mkpmap", 3, True),
    ("objects", 3, True), ("oconv", 3, True), ("OCTREE", 3, False),
    ("OPTFILE", 3, False), ("PCMAP", 2, False), ("PENUMBRAS", 3, False),
    ("pfilt", 2, True), ("PGMAP", 2, False), ("PICTURE", 3, False),
    ("QUALITY", 3, False), ("RAWFILE", 3, False), ("render", 3, True),
    ("REPORT", 3, False), ("RESOLUTION", 3, False), ("rpict", 3, True),
    ("rvu", 3, True), ("scene", 3, True), ("UP", 2, False),
    ("VARIABILITY", 3, False), ("view", 2, True), ("ZFILE", 2, False),
    ("ZONE", 2, False),
]

# What radpano does not use, and why (a note in the plan for each one the .rif sets).
IGNORED = {
    "AMBFILE": "radpano keeps its own frozen ambient file under results/ (overture.amb)",
    "OCTREE": "radpano builds its octrees under results/, never next to the model",
    "PICTURE": "the panorama's stages are results/<scene>/A.hdr ... E.hdr",
    "RAWFILE": "the panorama's stages are results/<scene>/A.hdr ... E.hdr",
    "ZFILE": "no distance pictures in a panorama",
    "RESOLUTION": "the panorama's size comes from the device and config output",
    "rpict": "rpict's options (pixel sampling, picture size) mean nothing for rtrace's rays",
    "pfilt": "stages C-E are reduced by gaussfilt (or pfilt) with the config's factors",
    "rvu": "no interactive preview",
    "REPORT": "Snakemake reports progress",
    "EXPOSURE": "the stages are photometric; stage T's tone mapper sets the display exposure",
    "EYESEP": "the interocular distance is config view.ipd",
    "mkillum": "mkillum is not run (illum files are traced as their own materials)",
    "mkpmap": "the plan decides whether to use a photon map and builds it (mkpmap)",
    "PGMAP": "the plan decides whether to use a photon map and builds it (mkpmap)",
    "PCMAP": "caustic photon maps are not used",
    "oconv": "radpano runs oconv -f itself",
    "objects": "listed for rad's dependency check only: not scene input",
    "OPTFILE": "radpano writes no options file",
}

QUAL = {"L": "LOW", "M": "MEDIUM", "H": "HIGH"}

# rtrace options a render= line may pin, with their number of values (0: a switch -x+/-)
RTRACE_ARITY = {"dt": 1, "dc": 1, "dj": 1, "ds": 1, "dr": 1, "dp": 1, "dv": 0, "ss": 1,
                "st": 1, "bv": 0, "av": 3, "aw": 1, "ab": 1, "aa": 1, "ar": 1, "ad": 1,
                "as": 1, "ae": 1, "aE": 1, "ai": 1, "aI": 1, "me": 3, "ma": 3, "mg": 1,
                "ms": 1, "lr": 1, "lw": 1, "u": 0, "i": 0, "I": 0}
# options of rpict or of a view: a panorama has no use for them (ignored with a note)
PICTURE_ARITY = {"ps": 1, "pt": 1, "pj": 1, "pm": 1, "pd": 1, "pa": 1, "x": 1, "y": 1,
                 "t": 1, "af": 1, "vh": 1, "vv": 1, "vo": 1, "va": 1, "vs": 1, "vl": 1,
                 "vt": 0, "vu": 3, "vp": 3, "vd": 3, "vf": 1}


class RifError(ValueError):
    """A .rif that cannot be imported."""


@dataclass
class Rif:
    """What radpano takes from a .rif (see the module's docstring)."""
    path: Path
    name: str
    files: list[str]                       # in oconv's order, relative to the .rif's folder
    illum: list[str]                       # the illum= files among them
    zone: dict[str, Any] | None            # {"kind": "interior"|"exterior", "box": [...]}
    view_name: str
    viewpoint: list[float]
    forward: list[float]                   # -vd
    render: dict[str, Any]                 # rtrace options pinned by render=
    quality: dict[str, Any]                # QUALITY, INDIRECT, VARIABILITY, DETAIL, PENUMBRAS
    notes: list[str] = field(default_factory=list)


def match_variable(word: str) -> tuple[str, bool] | None:
    """rad's variable for a name as written (its identifying letters, then a prefix)."""
    for full, nick, multi in VARIABLES:
        if len(word) >= nick and word[:nick] == full[:nick] and full.startswith(word):
            return full, multi
    return None


def read_variables(path: Path) -> tuple[dict[str, Any], dict[str, int]]:
    """name -> value (a list of lines for several-valued variables), name -> first line."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise RifError(f"{path}: cannot read: {exc.strerror}") from exc
    vals: dict[str, Any] = {}
    lines: dict[str, int] = {}
    logical: list[tuple[int, str]] = []
    buf, start = "", 0
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not buf:
            start = n
        if line.endswith("\\"):                 # a continued line
            buf += line[:-1] + " "
            continue
        buf += line
        if buf.strip():
            logical.append((start, buf))
        buf = ""
    if buf.strip():
        logical.append((start, buf))
    unknown = []
    for n, line in logical:
        if "=" not in line:
            raise RifError(f"{path}: line {n}: expected 'variable = value', got "
                           f"'{line.strip()[:80]}'")
        name, value = (s.strip() for s in line.split("=", 1))
        m = match_variable(name)
        if m is None:
            unknown.append(f"'{name}' (line {n})")
            continue
        full, multi = m
        lines.setdefault(full, n)
        if multi:
            vals.setdefault(full, []).append(value)
        else:
            vals[full] = value
    if unknown:
        raise RifError(f"{path}: unknown variable(s) {', '.join(unknown)}: rad knows "
                       + ", ".join(v for v, _, _ in VARIABLES))
    return vals, lines


def _words(path: Path, n: int, value: str) -> list[str]:
    try:
        return shlex.split(value)
    except ValueError as exc:
        raise RifError(f"{path}: line {n}: {exc}: {value[:80]}") from exc


def parse_zone(path: Path, n: int, value: str) -> dict[str, Any]:
    """ZONE= I|E xmin xmax ymin ymax zmin zmax."""
    w = value.split()
    if len(w) != 7 or w[0][:1].upper() not in "IE":
        raise RifError(f"{path}: line {n}: ZONE must be 'I|E xmin xmax ymin ymax zmin zmax', "
                       f"got '{value}'")
    try:
        b = [float(x) for x in w[1:]]
    except ValueError as exc:
        raise RifError(f"{path}: line {n}: ZONE: {exc}") from exc
    if any(b[2 * i + 1] - b[2 * i] <= 0 for i in range(3)):
        raise RifError(f"{path}: line {n}: ZONE box {b} has a side of size <= 0")
    return {"kind": "interior" if w[0][0].upper() == "I" else "exterior", "box": b}


def standard_view(code: str, zone: dict[str, Any] | None, path: Path,
                  n: int) -> tuple[list[float], list[float]] | None:
    """A standard view name's viewpoint and direction, as rad places them; None when
    `code` is not one."""
    i, pos = 0, [0, 0, 0]
    for k, (up, lo) in enumerate((("X", "x"), ("Y", "y"), ("Z", "z"))):
        if i < len(code) and code[i] in (up, lo):
            pos[k] = 1 if code[i] == up else -1
            i += 1
    if i < len(code) and code[i] in "vlahsc":
        i += 1
    if i != len(code) or not any(pos):
        return None
    if zone is None:
        where = f"line {n}: standard view" if n else "no view=, so rad's default view"
        raise RifError(f"{path}: {where} '{code}' is placed in the ZONE, and the .rif has "
                       "none (rad would take the octree's bounding cube): add ZONE= or a "
                       "view= with -vp and -vd")
    b = zone["box"]
    mult = 2.0 if zone["kind"] == "exterior" else 0.45
    dim = [b[2 * k + 1] - b[2 * k] for k in range(3)]
    cent = [b[2 * k] + 0.5 * dim[k] for k in range(3)]
    vp = [cent[k] + pos[k] * mult * dim[k] for k in range(3)]
    vd = [-pos[k] * dim[k] for k in range(3)]
    return vp, vd


def _view_file(path: Path, n: int, name: str) -> list[str]:
    """The view options in a view file (lines of -vp ... after a program name or VIEW=)."""
    f = path.parent / name
    if not f.is_file():
        raise RifError(f"{path}: line {n}: view file '{name}' does not exist ({f})")
    out: list[str] = []
    for line in f.read_text(errors="replace").splitlines():
        w = line.replace("VIEW=", " ").split()
        if any(t.startswith("-v") for t in w):
            out.extend(t for t in w if not t.startswith("rvu") and not t.startswith("rview"))
    return out


def parse_view(path: Path, n: int, value: str, zone: dict[str, Any] | None,
               notes: list[str]) -> tuple[str, list[float] | None, list[float] | None]:
    """A view= line: (name, -vp, -vd); options a panorama cannot use are noted."""
    w = _words(path, n, value)
    name = ""
    vp: list[float] | None = None
    vd: list[float] | None = [1.0, 0.0, 0.0]
    if w and not w[0].startswith("-"):
        name = w.pop(0)
        std = standard_view(name, zone, path, n)
        if std is not None:
            vp, vd = std
    i = 0
    while i < len(w):
        t = w[i]
        if t == "-vf" and i + 1 < len(w):
            w[i + 2:i + 2] = _view_file(path, n, w[i + 1])
            i += 2
            continue
        if t.startswith("-vt"):
            if t not in ("-vtv", "-vth", "-vta", "-vtl", "-vts", "-vtc"):
                raise RifError(f"{path}: line {n}: view type '{t}' unknown")
            if t != "-vtv":
                notes.append(f"view '{name or n}': {t} ignored (the panorama is its own type)")
            i += 1
            continue
        k = t[1:] if t.startswith("-") else ""
        if k in ("vp", "vd", "vu"):
            try:
                v = [float(x) for x in w[i + 1:i + 4]]
            except ValueError as exc:
                raise RifError(f"{path}: line {n}: {t}: {exc}") from exc
            if len(v) != 3:
                raise RifError(f"{path}: line {n}: {t} needs three numbers")
            if k == "vp":
                vp = v
            elif k == "vd":
                vd = v
            elif abs(v[2]) < 0.999 * math.hypot(*v) or v[2] < 0:
                raise RifError(f"{path}: line {n}: -vu {' '.join(w[i + 1:i + 4])}: radpano's "
                               "panoramas are Z up (only -vu 0 0 1)")
            i += 4
            continue
        if k in ("vh", "vv", "vo", "va", "vs", "vl"):
            notes.append(f"view '{name or n}': {t} {w[i + 1] if i + 1 < len(w) else ''} "
                         "ignored (a 360° panorama has no field of view, shift or clipping)")
            i += 2
            continue
        raise RifError(f"{path}: line {n}: view option '{t}' unknown")
    if vd is not None and math.hypot(vd[0], vd[1]) < 1e-9:
        notes.append(f"view '{name or n}': -vd {vd} is vertical: the panorama faces +X")
        vd = [1.0, 0.0, 0.0]
    return name, vp, vd


def parse_render(path: Path, n: int, value: str, notes: list[str]) -> dict[str, Any]:
    """render= options: rtrace's become pinned options; rpict's and the view's are noted."""
    w = _words(path, n, value)
    out: dict[str, Any] = {}
    i = 0
    while i < len(w):
        t = w[i]
        if not t.startswith("-") or len(t) < 2:
            raise RifError(f"{path}: line {n}: render=: expected an option, got '{t}'")
        k = t[1:]
        if k[-1:] in "+-" and k[:-1] in RTRACE_ARITY and RTRACE_ARITY[k[:-1]] == 0:
            out[k[:-1]] = k[-1] == "+"
            i += 1
            continue
        if k in RTRACE_ARITY and RTRACE_ARITY[k] == 0:
            out[k] = True                        # a bare switch turns it on
            i += 1
            continue
        if k in RTRACE_ARITY:
            m = RTRACE_ARITY[k]
            vals = w[i + 1:i + 1 + m]
            if len(vals) != m:
                raise RifError(f"{path}: line {n}: render=: {t} needs {m} value(s)")
            if k not in ("ae", "aE", "ai", "aI"):
                try:
                    [float(x) for x in vals]
                except ValueError as exc:
                    raise RifError(f"{path}: line {n}: render=: {t}: {exc}") from exc
            out[k] = _number(vals[0]) if m == 1 and k not in ("ae", "aE", "ai", "aI") \
                else " ".join(vals)
            i += 1 + m
            continue
        if k in PICTURE_ARITY or k[:2] in ("vt",):
            m = PICTURE_ARITY.get(k, 0)
            notes.append(f"render= {' '.join(w[i:i + 1 + m])} ignored (rpict's or the view's: "
                         "no meaning for a panorama's rays)")
            i += 1 + m
            continue
        raise RifError(f"{path}: line {n}: render=: option '{t}' is not an rtrace option "
                       "radpano knows")
    return out


def _number(s: str) -> int | float:
    f = float(s)
    return int(f) if f.is_integer() and "." not in s and "e" not in s.lower() else f


def _quality(path: Path, n: int, var: str, value: str) -> str:
    q = value.strip()[:1].upper()
    if q not in QUAL:
        raise RifError(f"{path}: line {n}: {var} must be LOW, MEDIUM or HIGH, got '{value}'")
    return QUAL[q]


def load_rif(path: Path | str, view: str | None = None) -> Rif:
    """The .rif at `path` (see the module's docstring); `view` names the view= to use."""
    path = Path(path)
    vals, lines = read_variables(path)
    notes: list[str] = []
    zone = parse_zone(path, lines["ZONE"], vals["ZONE"]) if "ZONE" in vals else None
    mats = [f for v in vals.get("materials", []) for f in _words(path, lines["materials"], v)]
    scene = [f for v in vals.get("scene", []) for f in _words(path, lines["scene"], v)]
    illum = [f for v in vals.get("illum", []) for f in _words(path, lines["illum"], v)]
    if not scene:
        raise RifError(f"{path}: no scene= files")
    files = [*mats, *scene, *illum]
    for f in files:
        if not (path.parent / f).is_file():
            raise RifError(f"{path}: file '{f}' (materials=/scene=/illum=) does not exist "
                           f"({path.parent / f})")
    if illum:
        notes.append(f"illum= {' '.join(illum)}: mkillum is not run; their surfaces are "
                     "traced as their own materials (after the scene, as rad's pre-mkillum "
                     "octree has them)")
    if "UP" in vals and vals["UP"].strip().upper().lstrip("+") != "Z":
        raise RifError(f"{path}: line {lines['UP']}: UP={vals['UP']}: radpano's panoramas "
                       "are Z up (only UP=Z)")
    quality: dict[str, Any] = {}
    for var in ("QUALITY", "VARIABILITY", "DETAIL"):
        if var in vals:
            quality[var] = _quality(path, lines[var], var, vals[var])
    if "INDIRECT" in vals:
        try:
            quality["INDIRECT"] = int(vals["INDIRECT"])
        except ValueError as exc:
            raise RifError(f"{path}: line {lines['INDIRECT']}: INDIRECT must be an integer, "
                           f"got '{vals['INDIRECT']}'") from exc
        if quality["INDIRECT"] < 0:
            raise RifError(f"{path}: line {lines['INDIRECT']}: INDIRECT must be >= 0")
    if "PENUMBRAS" in vals:
        b = vals["PENUMBRAS"].strip()[:1].upper()
        if b not in "TFYN10" or not b:
            raise RifError(f"{path}: line {lines['PENUMBRAS']}: PENUMBRAS must be True or "
                           f"False, got '{vals['PENUMBRAS']}'")
        quality["PENUMBRAS"] = b in "TY1"
    views = vals.get("view", []) or ["X"]
    chosen = None
    for v in views:
        w = v.split()
        if view is None or (w and w[0] == view):
            chosen = v
            break
    if chosen is None:
        have = [v.split()[0] for v in views if v.split() and not v.startswith("-")]
        raise RifError(f"{path}: no view named '{view}' (views: {', '.join(have) or 'none named'})")
    vn, vp, vd = parse_view(path, lines.get("view", 0), chosen, zone, notes)
    if vp is None:
        raise RifError(f"{path}: line {lines.get('view', 0)}: view '{vn or chosen}' has no "
                       "-vp (viewpoint)")
    if len(views) > 1:
        notes.append(f"{len(views)} view= lines: using '{vn or chosen.strip()[:40]}'")
    render: dict[str, Any] = {}
    for v in vals.get("render", []):
        render.update(parse_render(path, lines["render"], v, notes))
    for var, why in IGNORED.items():
        if var in vals:
            notes.append(f"{var}= ignored: {why}")
    return Rif(path, path.stem, files, illum, zone, vn, vp, vd, render, quality, notes)
