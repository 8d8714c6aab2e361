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

Options are read as rad's programs read them: an `@file` word in render= or view= is
replaced by that file's words (shell-like, `#` to the end of a line a comment, nested
@includes at most MAX_DEPTH deep; every name relative to the .rif's folder, where rad runs
its programs). A view's `-vf file` is replaced in place by the view options of the file's
view lines (rvu/rpict command lines or VIEW= lines, up to its first empty line: a
picture's header), so later options override earlier ones. render= takes rtrace's whole
option set (Radiance 6.0): the options that change the light are pinned; the ones about
running or output (-n -e -t -w -h -f.. -o.. -x -y), colour output, photon map files,
rpict's and the view's are noted and ignored; an unknown option is an error.

Standard view names (X, x, Y, ..., Xy, xYz: the letters x, y, z at most once each and in
that order, upper case for the positive side; an optional view type letter) are placed as
rad places them: from the zone's centre, 0.45 of its size toward that side (2 sizes for
an exterior zone), looking at the centre (up +Y for a view along Z alone).

A VR panorama is always level with Z up: a view's tilted, sideways or upside-down -vu or
a -vd with a vertical part is levelled (forward: -vd's horizontal part) with a note, and
a vertical -vd faces +X. A model whose UP= is another axis (X, Y, -X, -Y, -Z) is turned Z
up as a whole: every scene file through `!xform <rotation> file` (a command through
`| xform <rotation>`), its views and ZONE turned the same way before the view is
levelled (`Rif.turn`, noted). scene= words that start with '!' are commands oconv runs,
as rad allows (`'!gensky 7 12 17 | xform -rx -90'`); `Rif.inputs` are the files. An error
in an option read from an @include or a -vf file names the .rif's line and that file's
line.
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

# rtrace options a render= line may pin, with their number of values (0: a switch, given
# as -x, -x+, -x-, -x1 or -x0; a bare -x toggles it, as Radiance does)
RTRACE_ARITY = {"dt": 1, "dc": 1, "dj": 1, "ds": 1, "dr": 1, "dp": 1, "dv": 0, "ss": 1,
                "st": 1, "bv": 0, "av": 3, "aw": 1, "ab": 1, "aa": 1, "ar": 1, "ad": 1,
                "as": 1, "ae": 1, "aE": 1, "ai": 1, "aI": 1, "me": 3, "ma": 3, "mg": 1,
                "ms": 1, "lr": 1, "lw": 1, "am": 1, "u": 0, "i": 0, "I": 0}
# rtrace's switches before any option (Radiance 6.0), which a bare switch toggles
SWITCH_DEFAULTS = {"dv": True, "bv": True, "u": True, "i": False, "I": False}
# options that take a modifier name or a file of them, not a number
NAME_OPTIONS = ("ae", "aE", "ai", "aI")
SWITCH_ENDS = {"+": True, "1": True, "-": False, "0": False}

RUN = "program execution or output only: radpano runs rtrace itself"
COLOUR = ("radpano's stages are rtrace's RGB radiance: a spectral or other colour output "
          "would change what every stage holds")
RPICT = "rpict's: no meaning for a panorama's rays"
VIEW = "a view option: the view is view="
# options read and ignored with a note: name -> (number of values, a switch?, why)
IGNORED_OPTIONS: dict[str, tuple[int, bool, str]] = {
    **{k: (1, False, RUN) for k in ("n", "e", "x", "y", "t", "P", "PP", "ti", "tI", "te",
                                    "tE", "o", "r", "ro", "z", "S")},
    **{k: (0, True, RUN) for k in ("w", "h")},
    "ld": (0, True, "-ld+ would cut each of radpano's rays at its direction's length"),
    "af": (1, False, "radpano keeps its own frozen ambient file under results/"),
    "ac": (1, False, "the plan decides whether to use a photon map and builds it"),
    "aC": (1, False, "the plan decides whether to use a photon map and builds it"),
    "co": (0, True, COLOUR), "cs": (1, False, COLOUR), "cw": (2, False, COLOUR),
    "pc": (8, False, COLOUR),
    **{k: (0, False, COLOUR) for k in ("pRGB", "pXYZ", "pY", "pS", "pM", "pA")},
    **{k: (1, False, RPICT) for k in ("ps", "pt", "pj", "pm", "pd", "pa")},
    **{k: (1, False, VIEW) for k in ("vh", "vv", "vo", "va", "vs", "vl", "vf")},
    **{k: (3, False, VIEW) for k in ("vp", "vd", "vu")},
    **{f"vt{t}": (0, False, VIEW) for t in "vlahsc"},
}

# view options and their number of values (-vt? takes none)
VIEW_ARITY = {"vp": 3, "vd": 3, "vu": 3, "vh": 1, "vv": 1, "vo": 1, "va": 1, "vs": 1,
              "vl": 1, "vf": 1}
VIEW_TYPES = ("-vtv", "-vth", "-vta", "-vtl", "-vts", "-vtc")
# what names a view line in a view file or a picture's header (after any leading path)
VIEW_PROGRAMS = ("VIEW=", "rpict", "rvu", "rpiece", "rxpiece", "pinterp", "rview")
MAX_DEPTH = 8          # nested @includes or -vf files: deeper is taken as a cycle
MAX_HEADER = 1 << 20   # bytes of a view file or picture header read at most

Word = tuple[str, str]   # a word and where it was read ("model.rif: line 5", ...)


class RifError(ValueError):
    """A .rif that cannot be imported."""


@dataclass
class Rif:
    """What radpano takes from a .rif (see the module's docstring)."""
    path: Path
    name: str
    files: list[str]                       # oconv's arguments in its order (relative to the
                                           # .rif's folder; a '!command' is run there)
    illum: list[str]                       # the illum= files among them
    zone: dict[str, Any] | None            # {"kind": "interior"|"exterior", "box": [...]}
    view_name: str
    viewpoint: list[float]
    forward: list[float]                   # -vd
    render: dict[str, Any]                 # rtrace options pinned by render=
    quality: dict[str, Any]                # QUALITY, INDIRECT, VARIABILITY, DETAIL, PENUMBRAS
    notes: list[str] = field(default_factory=list)
    inputs: list[str] = field(default_factory=list)   # the files read (no commands)
    turn: str = ""                         # xform's rotation that made a model Z up


def match_variable(word: str) -> tuple[str, bool] | None:
    """rad's variable for a name as written (its identifying letters, then a prefix)."""
    for full, nick, multi in VARIABLES:
        if len(word) >= nick and word[:nick] == full[:nick] and full.startswith(word):
            return full, multi
    return None


def read_variables(path: Path) -> tuple[dict[str, Any], dict[str, int], dict[str, list[int]]]:
    """name -> value (a list of lines for several-valued variables), name -> first line,
    name -> the line of each value of a several-valued variable."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise RifError(f"{path}: cannot read: {exc.strerror}") from exc
    vals: dict[str, Any] = {}
    lines: dict[str, int] = {}
    each: dict[str, list[int]] = {}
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
            each.setdefault(full, []).append(n)
        else:
            vals[full] = value
    if unknown:
        raise RifError(f"{path}: unknown variable(s) {', '.join(unknown)}: rad knows "
                       + ", ".join(v for v, _, _ in VARIABLES))
    return vals, lines, each


def _words(path: Path, n: int, value: str) -> list[str]:
    try:
        return shlex.split(value)
    except ValueError as exc:
        raise RifError(f"{path}: line {n}: {exc}: {value[:80]}") from exc


def _rif_words(path: Path, n: int, value: str) -> list[Word]:
    """A .rif value's words, each with where it was read."""
    where = f"{path}: line {n}"
    return [(t, where) for t in _words(path, n, value)]


def _file_words(f: Path, label: str, where: str) -> list[Word]:
    """An options file's shell-like words, `#` to the end of a line a comment."""
    try:
        text = f.read_text(errors="replace")
    except OSError as exc:
        raise RifError(f"{where}: cannot read {label} ({f}): {exc.strerror}") from exc
    out: list[Word] = []
    for k, line in enumerate(text.splitlines(), start=1):
        at = f"{where}: {label} line {k}"
        try:
            out.extend((t, at) for t in shlex.split(line, comments=True))
        except ValueError as exc:
            raise RifError(f"{at}: {exc}: {line.strip()[:80]}") from exc
    return out


def expand_includes(path: Path, words: list[Word], depth: int = 0) -> list[Word]:
    """Words with each `@file` replaced by that file's words, as rad's programs expand
    them (nested ones too, at most MAX_DEPTH deep). Every include is named relative to
    the .rif's folder, where rad runs its programs."""
    out: list[Word] = []
    for word, where in words:
        if not word.startswith("@") or len(word) < 2:
            out.append((word, where))
            continue
        if depth >= MAX_DEPTH:
            raise RifError(f"{where}: '{word}': @includes nested more than {MAX_DEPTH} deep "
                           "(does a file include itself?)")
        f = path.parent / word[1:]
        if not f.is_file():
            raise RifError(f"{where}: include file '{word}' does not exist ({f})")
        out.extend(expand_includes(path, _file_words(f, f"'{word}'", where), depth + 1))
    return out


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


def _header_lines(f: Path, where: str) -> list[str]:
    """A view file's text lines up to its first empty one: Radiance reads a view file as a
    header, so a picture's header (its VIEW= lines) and nothing of its pixels is read."""
    lines: list[str] = []
    size = 0
    try:
        with f.open("rb") as fh:
            while size < MAX_HEADER:
                raw = fh.readline(MAX_HEADER)
                line = raw.rstrip(b"\r\n").decode("latin-1")
                if not raw or not line:
                    break
                size += len(raw)
                lines.append(line)
    except OSError as exc:
        raise RifError(f"{where}: cannot read view file ({f}): {exc.strerror}") from exc
    return lines


def _view_line_words(line: str) -> tuple[list[str], bool]:
    """The words after a view line's program name (rvu, rpict, ... or VIEW=), and whether
    it had one; a line of bare -v options has none."""
    if line.lstrip().startswith("VIEW="):
        line = line.replace("VIEW=", "VIEW= ", 1)
    w = line.split()
    if not w:
        return [], True
    base = w[0].replace("\\", "/").rsplit("/", 1)[-1]
    if base.startswith(VIEW_PROGRAMS):
        return w[1:], True
    return (w, False) if w[0].startswith("-v") else ([], True)


def _view_options(words: list[str], at: str) -> list[Word]:
    """The view options among a view line's words (the others are skipped, as Radiance
    skips an rpict command line's other options)."""
    out: list[Word] = []
    i = 0
    while i < len(words):
        t = words[i]
        m = 0 if t.startswith("-vt") else VIEW_ARITY.get(t[1:]) if t[:1] == "-" else None
        if m is None:
            i += 1
            continue
        out.extend((x, at) for x in words[i:i + 1 + m])
        i += 1 + m
    return out


def _view_file(path: Path, name: Word, notes: list[str], depth: int) -> list[Word]:
    """The view options of a -vf file (a view file written by rvu or rpict, or a picture
    whose header has VIEW= lines), in their order; -vf in it is followed too."""
    fname, where = name
    f = path.parent / fname
    if not f.is_file():
        raise RifError(f"{where}: view file '{fname}' does not exist ({f})")
    out: list[Word] = []
    for k, line in enumerate(_header_lines(f, where), start=1):
        at = f"{where}: view file '{fname}' line {k}"
        words, named = _view_line_words(line)
        if words and not named:
            notes.append(f"{at}: view options without a program name or VIEW=: Radiance "
                         "skips such a line; radpano reads it")
        out.extend(_view_options(words, at))
    return expand_view_files(path, out, notes, depth + 1)


def expand_view_files(path: Path, words: list[Word], notes: list[str],
                      depth: int = 0) -> list[Word]:
    """View words with each `-vf file` replaced by the file's view options, in place, so
    that the options after it override the file's (as Radiance reads them)."""
    out: list[Word] = []
    i = 0
    while i < len(words):
        t, where = words[i]
        if t != "-vf":
            out.append(words[i])
            i += 1
            continue
        if i + 1 >= len(words):
            raise RifError(f"{where}: -vf needs a view file name")
        if depth >= MAX_DEPTH:
            raise RifError(f"{where}: -vf {words[i + 1][0]}: view files nested more than "
                           f"{MAX_DEPTH} deep (does a view file name itself?)")
        out.extend(_view_file(path, words[i + 1], notes, depth))
        i += 2
    return out


def _vector(words: list[Word], i: int) -> list[float]:
    """The three numbers after words[i] (-vp, -vd or -vu); -vd and -vu not zero."""
    t, where = words[i]
    vals = words[i + 1:i + 4]
    if len(vals) != 3:
        raise RifError(f"{where}: {t} needs three numbers")
    try:
        v = [float(x) for x, _ in vals]
    except ValueError as exc:
        raise RifError(f"{where}: {t} {' '.join(x for x, _ in vals)}: {exc}") from exc
    if t != "-vp" and not any(v):
        raise RifError(f"{where}: {t} 0 0 0: a direction cannot be zero")
    return v


def _fmt(v: list[float]) -> str:
    return " ".join(f"{x:g}" for x in v)


def level_view(label: str, vd: list[float], vu: list[float], notes: list[str]) -> list[float]:
    """The panorama's forward: -vd's horizontal part (a VR panorama is always level, Z up),
    +X when -vd is vertical; a note says what was changed."""
    size, flat = math.hypot(*vd), math.hypot(vd[0], vd[1])
    up_ok = vu[2] >= (1 - 1e-9) * math.hypot(*vu)
    if flat <= 1e-9 * size:
        tilt = "" if up_ok else f" (its -vu {_fmt(vu)} levelled to Z up)"
        notes.append(f"view '{label}': -vd {_fmt(vd)} is vertical: the panorama faces +X{tilt}")
        return [1.0, 0.0, 0.0]
    forward = [vd[0], vd[1], 0.0]
    if abs(vd[2]) > 1e-9 * size or not up_ok:
        notes.append(f"view '{label}': levelled (a VR panorama is always level, Z up): -vu "
                     f"{_fmt(vu)} -vd {_fmt(vd)} taken as -vu 0 0 1 and forward {_fmt(forward)}")
    return forward


def _view_type(t: str, where: str, label: str, notes: list[str]) -> None:
    if t not in VIEW_TYPES:
        raise RifError(f"{where}: view type '{t}' unknown")
    if t != "-vtv":
        notes.append(f"view '{label}': {t} ignored (the panorama is its own type)")


def parse_view(path: Path, n: int, value: str, zone: dict[str, Any] | None,
               notes: list[str], rot: Any = None
               ) -> tuple[str, list[float] | None, list[float] | None]:
    """A view= line: (name, -vp, forward); @includes and -vf files are read in place, the
    view is turned by `rot` (a model whose UP= is not Z), levelled, and options a
    panorama cannot use are noted. `zone` is the model's own (not turned)."""
    words = _rif_words(path, n, value)
    name = ""
    vp: list[float] | None = None
    vd, vu = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    if words and not words[0][0].startswith(("-", "@")):
        name = words.pop(0)[0]
        std = standard_view(name, zone, path, n)
        if std is not None:
            vp, vd = std
            if not (vd[0] or vd[1]):             # rad's up for a view along Z: +Y
                vu = [0.0, 1.0, 0.0]
            if name[-1] in "lahsc":
                _view_type(f"-vt{name[-1]}", f"{path}: line {n}", name, notes)
    label = name or str(n)
    words = expand_view_files(path, expand_includes(path, words), notes)
    i = 0
    while i < len(words):
        t, where = words[i]
        if t.startswith("-vt"):
            _view_type(t, where, label, notes)
            i += 1
            continue
        k = t[1:] if t.startswith("-") else ""
        if k in ("vp", "vd", "vu"):
            v = _vector(words, i)
            vp, vd, vu = (v, vd, vu) if k == "vp" else (vp, v, vu) if k == "vd" else (vp, vd, v)
            i += 4
            continue
        if k in VIEW_ARITY:
            arg = words[i + 1][0] if i + 1 < len(words) else ""
            notes.append(f"view '{label}': {t} {arg} ignored (a 360° panorama has no field "
                         "of view, shift or clipping)")
            i += 2
            continue
        raise RifError(f"{where}: view option '{t}' unknown")
    rot = rot or (lambda v: v)
    return name, (None if vp is None else rot(vp)), level_view(label, rot(vd), rot(vu), notes)


def _switch(k: str, out: dict[str, Any], notes: list[str]) -> bool:
    """An rtrace switch (-u, -u+, -u-, -u1, -u0) put into `out`; False if `k` is not one.
    A bare switch toggles it (from rtrace's default, or from an earlier render= one)."""
    if RTRACE_ARITY.get(k) == 0:
        was = out.get(k, SWITCH_DEFAULTS[k])
        out[k] = not was
        notes.append(f"render= -{k}: a bare switch toggles it (-{k}{'+' if was else '-'} "
                     f"before): -{k}{'-' if was else '+'}")
        return True
    if k[-1:] in SWITCH_ENDS and RTRACE_ARITY.get(k[:-1]) == 0:
        out[k[:-1]] = SWITCH_ENDS[k[-1]]
        return True
    return False


def _pinned(words: list[Word], i: int, out: dict[str, Any]) -> int:
    """An rtrace option with values put into `out`; the index after it."""
    t, where = words[i]
    k, m = t[1:], RTRACE_ARITY[t[1:]]
    vals = [x for x, _ in words[i + 1:i + 1 + m]]
    if len(vals) != m:
        raise RifError(f"{where}: render=: {t} needs {m} value(s)")
    if k in NAME_OPTIONS:
        out[k] = vals[0]
        return i + 1 + m
    try:
        [float(x) for x in vals]
    except ValueError as exc:
        raise RifError(f"{where}: render=: {t} {' '.join(vals)}: {exc}") from exc
    out[k] = _number(vals[0]) if m == 1 else " ".join(vals)
    return i + 1 + m


def _ignored(words: list[Word], i: int) -> tuple[int, str] | None:
    """An option read and ignored: (how many words it takes, why); None if unknown."""
    t, where = words[i]
    k = t[1:]
    nxt = words[i + 1][0] if i + 1 < len(words) else ""
    if k == "f" or (k == "e" and any(c in nxt for c in "=:")):
        raise RifError(f"{where}: render=: {t} {nxt}: function files and expressions in "
                       "render= are not supported (radpano cannot pass them on)")
    if k in IGNORED_OPTIONS:
        return 1 + IGNORED_OPTIONS[k][0], IGNORED_OPTIONS[k][2]
    base = IGNORED_OPTIONS.get(k[:-1])
    if k[-1:] in SWITCH_ENDS and base is not None and base[1]:
        return 1, base[2]
    if k[:1] == "f" and len(k) in (2, 3) and k[1] in "afd" and k[2:] in ("", "a", "f", "d", "c"):
        return 1, RUN                            # -fa, -ffc, ...: input/output formats
    if k[:1] == "o":
        return 1, RUN                            # -ov, -odv, ...: what each ray outputs
    if k == "ap":
        bandwidth = i + 2 < len(words) and words[i + 2][0].isdigit()
        return 3 if bandwidth else 2, ("the plan decides whether to use a photon map and "
                                       "builds its own (mkpmap)")
    return None


def parse_render(path: Path, n: int, value: str, notes: list[str]) -> dict[str, Any]:
    """render= options (@includes read in place): rtrace's become pinned options; the
    ones about running or output, rpict's and the view's are noted."""
    words = expand_includes(path, _rif_words(path, n, value))
    out: dict[str, Any] = {}
    i = 0
    while i < len(words):
        t, where = words[i]
        if not t.startswith("-") or len(t) < 2:
            raise RifError(f"{where}: render=: expected an option, got '{t}'")
        if _switch(t[1:], out, notes):
            i += 1
            continue
        if t[1:] in RTRACE_ARITY:
            i = _pinned(words, i, out)
            continue
        ign = _ignored(words, i)
        if ign is None:
            raise RifError(f"{where}: render=: option '{t}' is not an rtrace option "
                           "radpano knows")
        m, why = ign
        if i + m > len(words):
            raise RifError(f"{where}: render=: {t} needs {m - 1} value(s)")
        notes.append(f"render= {' '.join(x for x, _ in words[i:i + m])} ignored ({why})")
        i += m
    return out


def _number(s: str) -> int | float:
    f = float(s)
    return int(f) if f.is_integer() and "." not in s and "e" not in s.lower() else f


def _quality(path: Path, n: int, var: str, value: str) -> str:
    q = value.strip()[:1].upper()
    if q not in QUAL:
        raise RifError(f"{path}: line {n}: {var} must be LOW, MEDIUM or HIGH, got '{value}'")
    return QUAL[q]


def _scene_files(path: Path, vals: dict[str, Any],
                 each: dict[str, list[int]]) -> tuple[list[str], list[str], list[str]]:
    """materials=, scene= and illum= in oconv's order, the illum ones, and the files
    among them: a word that starts with '!' (rad's quoted '!gensky ... | xform ...') is a
    command oconv runs from the .rif's folder, not a file."""
    got = {var: [f for v, n in zip(vals.get(var, []), each.get(var, []))
                 for f in _words(path, n, v)] for var in ("materials", "scene", "illum")}
    if not got["scene"]:
        raise RifError(f"{path}: no scene= files")
    files = [*got["materials"], *got["scene"], *got["illum"]]
    inputs = [f for f in files if not f.startswith("!")]
    for f in inputs:
        if not (path.parent / f).is_file():
            raise RifError(f"{path}: file '{f}' (materials=/scene=/illum=) does not exist "
                           f"({path.parent / f})")
    return files, got["illum"], inputs


# UP= axis -> (xform's rotation that turns it to +Z, the same on a point or direction)
TURNS: dict[str, tuple[str, Any]] = {
    "Z": ("", lambda v: [v[0], v[1], v[2]]),
    "Y": ("-rx 90", lambda v: [v[0], -v[2], v[1]]),
    "-Y": ("-rx -90", lambda v: [v[0], v[2], -v[1]]),
    "X": ("-ry -90", lambda v: [-v[2], v[1], v[0]]),
    "-X": ("-ry 90", lambda v: [v[2], v[1], -v[0]]),
    "-Z": ("-rx 180", lambda v: [v[0], -v[1], -v[2]]),
}


def up_axis(path: Path, n: int, value: str) -> str:
    """UP= as one of TURNS' keys; RifError naming the value otherwise."""
    up = value.strip().upper()
    up = up[1:] if up.startswith("+") else up
    if up not in TURNS:
        raise RifError(f"{path}: line {n}: UP={value.strip()}: UP must name an axis "
                       "(X, Y, Z, -X, -Y or -Z)")
    return up


def turned_files(files: list[str], turn: str) -> list[str]:
    """oconv's arguments with each file and command turned by xform (`turn`)."""
    if not turn:
        return list(files)
    return [f"{f} | xform {turn}" if f.startswith("!") else f"!xform {turn} {f}"
            for f in files]


def turned_zone(zone: dict[str, Any] | None, rot: Any) -> dict[str, Any] | None:
    """A ZONE's box turned (its corners, sorted again per axis)."""
    if zone is None:
        return None
    b = zone["box"]
    lo, hi = rot([b[0], b[2], b[4]]), rot([b[1], b[3], b[5]])
    box = [v for k in range(3) for v in (min(lo[k], hi[k]), max(lo[k], hi[k]))]
    return {**zone, "box": box}


def _quality_vars(path: Path, vals: dict[str, Any], lines: dict[str, int]) -> dict[str, Any]:
    """QUALITY, VARIABILITY, DETAIL, INDIRECT and PENUMBRAS, checked."""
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
    return quality


def _choose_view(path: Path, views: list[tuple[str, int]], view: str | None) -> tuple[str, int]:
    """The view= line (its value and line) named `view`, or the first."""
    for v, n in views:
        w = v.split()
        if view is None or (w and w[0] == view):
            return v, n
    have = [v.split()[0] for v, _ in views if v.split() and not v.startswith("-")]
    raise RifError(f"{path}: no view named '{view}' (views: {', '.join(have) or 'none named'})")


def load_rif(path: Path | str, view: str | None = None) -> Rif:
    """The .rif at `path` (see the module's docstring); `view` names the view= to use."""
    path = Path(path)
    vals, lines, each = read_variables(path)
    notes: list[str] = []
    zone = parse_zone(path, lines["ZONE"], vals["ZONE"]) if "ZONE" in vals else None
    files, illum, inputs = _scene_files(path, vals, each)
    if illum:
        notes.append(f"illum= {' '.join(illum)}: mkillum is not run; their surfaces are "
                     "traced as their own materials (after the scene, as rad's pre-mkillum "
                     "octree has them)")
    up = up_axis(path, lines["UP"], vals["UP"]) if "UP" in vals else "Z"
    turn, rot = TURNS[up]
    quality = _quality_vars(path, vals, lines)
    views = list(zip(vals["view"], each["view"])) if "view" in vals else [("X", 0)]
    chosen, n = _choose_view(path, views, view)
    vn, vp, vd = parse_view(path, n, chosen, zone, notes, rot)
    if vp is None:
        raise RifError(f"{path}: line {n}: view '{vn or chosen}' has no -vp (viewpoint)")
    if len(views) > 1:
        notes.append(f"{len(views)} view= lines: using '{vn or chosen.strip()[:40]}'")
    render: dict[str, Any] = {}
    for v, n in zip(vals.get("render", []), each.get("render", [])):
        render.update(parse_render(path, n, v, notes))
    for var, why in IGNORED.items():
        if var in vals:
            notes.append(f"{var}= ignored: {why}")
    if turn:
        notes.append(f"UP={vals['UP'].strip()}: the model is turned Z up (xform {turn}: "
                     "every scene file and command, the views and the ZONE), as a VR "
                     "panorama is Z up")
    return Rif(path, path.stem, turned_files(files, turn), illum, turned_zone(zone, rot),
               vn, vp, vd, render, quality, notes, inputs, turn)
