"""The files a scene's primitives name (function files, data files, pictures, fonts, BSDFs,
instance octrees, meshes), found as Radiance finds them, and the scene made ready for a
working directory that is not the model's.

Radiance looks a name up (its getpath) as follows: an absolute name as it is; a name that
starts with `.` (`./pics/wall.hdr`, `../data/x.dat`) relative to the program's current
directory, with no search; `~` from a home directory; any other name in each folder of
RAYPATH in turn. `rad` runs every program from the .rif's folder, so a model's `./` names
mean "beside the model". radpano's programs run in the working directory, so:

- `references` lists every file a primitive names, with the kind of file, by type (the
  string-argument positions Radiance's loaders read); `resolve` finds one as Radiance
  would from the model's folder;
- `check` returns one message per name that cannot be found (the file, the primitive, the
  scene file and line that names it, and what to do: a name from Radiance's standard
  library says so), per inline command that failed (xform only warns), and per program
  an inline command runs that its shell did not find;
- `relocate` rewrites the `.`-relative names of an expanded scene to absolute paths, so
  the octree's primitives name the same files from any working directory.

Contract: nothing here prints or exits; `check` returns messages, and the callers stop.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

from radpano.radscene import Primitive, inline_commands, parse

# type -> (string-argument index, kind of file) for every argument Radiance opens
FILE_ARGS: dict[str, tuple[tuple[int, str], ...]] = {
    "brightfunc": ((1, "function file"),),
    "colorfunc": ((3, "function file"),),
    "texfunc": ((3, "function file"),),
    "mixfunc": ((3, "function file"),),
    "plasfunc": ((1, "function file"),),
    "metfunc": ((1, "function file"),),
    "transfunc": ((1, "function file"),),
    "specfunc": ((1, "function file"),),
    "prism1": ((4, "function file"),),
    "prism2": ((8, "function file"),),
    "BRTDfunc": ((9, "function file"),),
    "brightdata": ((1, "data file"), (2, "function file")),
    "plasdata": ((1, "data file"), (2, "function file")),
    "metdata": ((1, "data file"), (2, "function file")),
    "transdata": ((1, "data file"), (2, "function file")),
    "specdata": ((1, "data file"), (2, "function file")),
    "specfile": ((0, "data file"),),
    "mixdata": ((3, "data file"), (4, "function file")),
    "colordata": ((3, "data file"), (4, "data file"), (5, "data file"),
                  (6, "function file")),
    "texdata": ((3, "data file"), (4, "data file"), (5, "data file"), (6, "function file")),
    "colorpict": ((3, "picture"), (4, "function file")),
    "mixpict": ((3, "picture"), (4, "function file")),
    "specpict": ((1, "picture"), (2, "function file")),
    "brighttext": ((0, "font"), (1, "text file")),
    "colortext": ((0, "font"), (1, "text file")),
    "mixtext": ((2, "font"), (3, "text file")),
    "BSDF": ((1, "BSDF file"), (5, "function file")),
    "aBSDF": ((0, "BSDF file"), (4, "function file")),
    "instance": ((0, "octree"),),
    "mesh": ((0, "mesh"),),
}

# Radiance's standard library files that some builds leave out (the pinned pyradiance
# wheel's lib/ has the cal files of Radiance's source tree, not the supplementary library
# of patterns, pictures and fonts a full installation has in /usr/local/lib/ray)
LIBRARY_FILES = frozenset("""
Earth.cal He.cal He3.cal adobe.cal ball.cal brick.cal brickweave.cal carpet.cal climit.cal
corrug.cal covelight.cal cyl.cal dichroic.cal dirt.cal fisheye.cal fishgeom.cal fprism.cal
glazing.cal globe.cal gloss.cal grating.cal jigglepic.cal lcp0.cal limit.cal marble.cal
orange.cal picture.cal plink.cal prism.cal retrorefl.cal serraglaze.cal slate.cal tim1.cal
weave.cal winxmit.cal woodpat.cal woodtex.cal wrinkle.cal
Pix.fnt PixOblique.fnt Verdana.fnt VerdanaBold.fnt VerdanaItalic.fnt VerdanaBoldItalic.fnt
Veerdana.fnt VeerdanaBold.fnt VeerdanaItalic.fnt VeerdanaBoldItalic.fnt helvet.fnt
hexbit4x1.fnt
Earth.hdr alberta.hdr bird.hdr bowl.hdr brick.hdr brickweave.hdr cabin.hdr cloudEarth.hdr
forestfl.hdr gargoyle.hdr lion.hdr oakfloor.hdr owl.hdr pine.hdr pinebark.hdr plaque.hdr
podlife.hdr richgrove.hdr shingle.hdr summercab.hdr thinker.hdr tulips.hdr vase.hdr
""".split())


@dataclass(frozen=True)
class Reference:
    """One file a primitive names."""
    name: str            # as written
    kind: str            # "function file", "data file", "picture", ...
    type: str            # the primitive's type
    primitive: str       # the primitive's name


def references(prims: Iterable[Primitive]) -> list[Reference]:
    """Every file the primitives name, in scene order; a "." (no file) is no reference,
    nor a text file given as "." (the text follows inline)."""
    out: list[Reference] = []
    for p in prims:
        for i, kind in FILE_ARGS.get(p.type, ()):
            if i < len(p.sargs) and p.sargs[i] != ".":
                out.append(Reference(p.sargs[i], kind, p.type, p.name))
    return out


def search_path(env: Mapping[str, str]) -> list[str]:
    """RAYPATH's folders, in order (Radiance's default when unset: the current folder)."""
    return [d for d in env.get("RAYPATH", ".").split(os.pathsep) if d]


def resolve(name: str, model_dir: Path | str, raypath: Iterable[str],
            workdir: Path | str | None = None) -> Path | None:
    """Where Radiance finds `name` in radpano's run: a `.`-relative name beside the model
    (relocate makes it so), any other on RAYPATH, whose relative folders ("." first) are
    the working directory's, where rtrace runs; None if nowhere."""
    base = Path(model_dir)
    work = Path.cwd() if workdir is None else Path(workdir)
    if os.path.isabs(name):
        return Path(name) if os.access(name, os.R_OK) else None
    if name.startswith("."):
        p = base / name
        return p if os.access(p, os.R_OK) else None
    if name.startswith("~"):
        p = Path(os.path.expanduser(name))
        return p if os.access(p, os.R_OK) else None
    for d in raypath:
        p = (Path(d) if os.path.isabs(d) else work / d) / name
        if p.is_file() and os.access(p, os.R_OK):
            return p
    return None


def where_named(word: str, files: Iterable[str], model_dir: Path) -> str:
    """'materials.rad line 12' for the first scene file (or file an inline xform reads)
    whose line holds `word` as a word; '' when none does (a generator's output)."""
    seen: list[str] = [f for f in files if not f.startswith("!")]
    seen += [w for c in inline_commands(list(files), model_dir)
             for w in str(c["command"]).split()
             if not w.startswith(("-", "!")) and (model_dir / w).is_file()]
    pattern = re.compile(rf"(^|\s|[\"']){re.escape(word)}($|\s|[\"'])")
    for f in dict.fromkeys(seen):
        path = Path(f) if os.path.isabs(f) else model_dir / f
        try:
            lines = path.read_text(errors="replace").splitlines()
        except OSError:
            continue
        for n, line in enumerate(lines, start=1):
            if pattern.search(line.split("#", 1)[0] if not line.lstrip().startswith("!")
                              else line):
                return f"{f} line {n}"
    return ""


# Radiance's picture files by their usual names (Radiance's own library renamed its .pic
# pictures .hdr, so older models name pictures that are now there under .hdr)
PICTURE_SUFFIXES = {".hdr", ".pic", ".rgbe", ".xyze", ".hdri"}


def missing_message(ref: Reference, where: str, model_dir: Path,
                    raypath: list[str]) -> str:
    """One missing file, said whole: what names it, where it was looked for, what to do."""
    named = f"named in {where}" if where else "named in the output of an inline command"
    head = (f"{ref.kind} '{ref.name}' of {ref.type} '{ref.primitive}' ({named}) "
            "does not exist")
    if ref.name.startswith(".") or os.path.isabs(ref.name):
        place = Path(ref.name) if os.path.isabs(ref.name) else model_dir / ref.name
        return f"{head}: {place} (a name starting with '.' is relative to the model's folder)"
    looked = ", ".join(d if os.path.isabs(d) else f"{d} (the working directory)"
                       for d in raypath)
    msg = f"{head}: not on RAYPATH ({looked})"
    if Path(ref.name).name in LIBRARY_FILES:
        msg += (f". '{ref.name}' is part of Radiance's standard library, which this "
                "Radiance's lib/ lacks (the pinned wheel has only the cal files of "
                "Radiance's source): set RAYPATH to a complete Radiance library (a "
                "Radiance installation's lib/ray, e.g. RAYPATH=/usr/local/lib/ray), "
                "which radpano searches after its own")
    if ref.kind == "picture":
        stem = Path(ref.name).stem
        alike = sorted({str(p) for d in raypath for p in
                        Path(d if os.path.isabs(d) else model_dir / d).glob(f"{stem}.*")
                        if p.suffix.lower() in PICTURE_SUFFIXES and p.is_file()})
        if alike:
            msg += (f"; the same picture under another name is there ({', '.join(alike)}): "
                    "name it in the model, or copy it to the name the model gives")
    return msg


def failed_commands(xform_stderr: str) -> list[str]:
    """The inline commands xform reported as failed ("bad status", "cannot find"):
    oconv and xform only warn and go on with an empty file."""
    bad = re.findall(r'bad status from "!?(.*?)"', xform_stderr)
    return list(dict.fromkeys(bad))


# a shell's report of a program it could not run: dash "sh: 1: prog: not found", bash
# "bash: line 1: prog: command not found"
NOT_FOUND = re.compile(r"^(?:\S*sh: (?:line )?\d+: )?([\w.+-]+): (?:command )?not found\s*$",
                       re.M)


def missing_programs(xform_stderr: str) -> list[str]:
    """The programs an inline command's shell could not find (xform then reads an empty
    file and only warns, so the scene silently loses what the command made)."""
    return list(dict.fromkeys(NOT_FOUND.findall(xform_stderr)))


def _programs(command: str) -> list[str]:
    """The program of each stage of a shell pipeline ('genblinds ... | xform ...')."""
    return [seg.split()[0] for seg in re.split(r"[|;&]+", command) if seg.split()]


def check(prims: list[Primitive], files: list[str], model_dir: Path | str,
          env: Mapping[str, str], xform_stderr: str = "") -> list[str]:
    """One message per file the scene names that Radiance would not find from the
    model's folder, and per inline command that failed; [] when all is there."""
    model_dir = Path(model_dir)
    raypath = search_path(env)
    out: list[str] = []
    done: set[str] = set()
    for ref in references(prims):
        if ref.name in done or resolve(ref.name, model_dir, raypath) is not None:
            continue
        done.add(ref.name)
        out.append(missing_message(ref, where_named(ref.name, files, model_dir),
                                   model_dir, raypath))
    cmds = inline_commands(files, model_dir)
    for bad in failed_commands(xform_stderr):
        at = next((f"{c['file']} line {c['line']}" for c in cmds
                   if str(c["command"]).strip() == bad.strip()), "")
        lines = [ln.strip() for ln in xform_stderr.splitlines()
                 if "warning" not in ln and ln.strip()]
        why = f": {'; '.join(lines)}" if lines else ""
        out.append(f"inline command '!{bad}'{f' ({at})' if at else ''} failed{why}")
    for prog in missing_programs(xform_stderr):
        users = [c for c in cmds if prog in _programs(str(c["command"]))]
        where = "; ".join(f"'!{str(c['command']).strip()}' ({c['file']} line {c['line']})"
                          for c in users) or "an inline command"
        out.append(f"program '{prog}' not found: {where} runs it, and neither this "
                   f"Radiance nor PATH has it, so what it makes would be left out of the "
                   f"scene; install it (a Radiance installation's bin/ on PATH)")
    return out


def needs_relocation(prims: Iterable[Primitive]) -> bool:
    """Whether any primitive names a file relative to the current folder ('./x', '../x')."""
    return any(r.name.startswith(".") for r in references(prims))


def relocate(prims: Iterable[Primitive], model_dir: Path | str) -> list[Primitive]:
    """The primitives with every '.'-relative file name made absolute from `model_dir`."""
    base = Path(model_dir).resolve()
    out: list[Primitive] = []
    for p in prims:
        idx = {i for i, _ in FILE_ARGS.get(p.type, ())}
        sargs = [str(base / a) if i in idx and a.startswith(".") and a != "." else a
                 for i, a in enumerate(p.sargs)]
        out.append(Primitive(p.modifier, p.type, p.name, sargs, list(p.fargs)))
    return out


def _word(s: str) -> str:
    return f'"{s}"' if (not s or any(c.isspace() for c in s)) else s


def write_scene(prims: Iterable[Primitive]) -> str:
    """Scene text of the primitives (reals written so they read back bit for bit)."""
    out: list[str] = []
    for p in prims:
        if p.type == "alias":
            orig = p.sargs[0] if p.sargs else p.modifier
            out.append(f"{_word(p.modifier)} alias {_word(p.name)} {_word(orig)}\n")
            continue
        out.append(f"{_word(p.modifier)} {p.type} {_word(p.name)}\n"
                   f"{len(p.sargs)} {' '.join(_word(a) for a in p.sargs)}\n0\n"
                   f"{len(p.fargs)} {' '.join(repr(float(x)) for x in p.fargs)}\n")
    return "".join(out)


def relocated_text(text: str, model_dir: Path | str) -> str:
    """An expanded scene's text with its '.'-relative file names made absolute."""
    return write_scene(relocate(parse(text, "xform output"), model_dir))
