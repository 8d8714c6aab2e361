"""A Radiance scene reader: words, primitives, and the scene expanded by xform.

Contract: `expand` runs the scene files through `xform`, which runs their inline `!`
commands (genbox, xform, ...) and follows their includes, and returns the concatenated
scene text; `parse` turns expanded text (no `!` command left) into `Primitive`s in file
order; `tokenize` splits text into words with their line numbers (quotes group words).
Every error is a `PlanError` naming where (the file or "xform output", the line) and the
bad word or count.
"""
from __future__ import annotations

import shlex
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from radpano.radenv import radiance_error


class PlanError(RuntimeError):
    """The scene could not be expanded or parsed."""


@dataclass
class Primitive:
    """One primitive: `modifier type name`, its string and real arguments (the integer
    arguments, always 0 in practice, are skipped)."""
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


# Radiance's primitive types (an alias's reference is told from the next primitive's
# modifier by the word after it: a type name follows a modifier)
TYPES = frozenset("""
source sphere bubble polygon cone cup cylinder tube ring instance mesh light illum glow
spotlight mirror mist prism1 prism2 plastic metal trans plastic2 metal2 trans2 dielectric
interface glass plasfunc metfunc transfunc BRTDfunc plasdata metdata transdata BSDF aBSDF
antimatter ashik2 WGMDfunc texfunc texdata colorfunc brightfunc colordata brightdata
colorpict colortext brighttext mixfunc mixdata mixpict mixtext alias spectrum specfile
specfunc specdata specpict
""".split())


def _alias_reference(tok: list[tuple[str, int]], i: int) -> bool:
    """Whether tok[i] is an alias's reference (`mod alias name reference`) rather than the
    next primitive's modifier: a modifier is followed by a type name."""
    if i + 1 < len(tok) and tok[i + 1][0] in TYPES:
        return False
    return not tok[i][0].startswith(("#", "!"))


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
            orig = mod
            if i < len(tok) and _alias_reference(tok, i):
                orig = tok[i][0]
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


def run_xform(files: Iterable[Path | str], cwd: Path | str,
              env: dict[str, str]) -> subprocess.CompletedProcess:
    """xform over the scene's files from `cwd` (inline commands run there). An argument
    that starts with '!' is a command, as oconv and rad take one; xform does not, so then
    every argument goes to xform's standard input as an inline command (a file as
    `!xform file`), in order."""
    files = [str(f) for f in files]
    if not any(f.startswith("!") for f in files):
        return subprocess.run(["xform", *files], cwd=cwd, env=env, capture_output=True,
                              text=True)
    text = "".join(f"{f}\n" if f.startswith("!") else f"!xform {shlex.quote(f)}\n"
                   for f in files)
    return subprocess.run(["xform"], cwd=cwd, env=env, input=text, capture_output=True,
                          text=True)


def expand(files: Iterable[Path | str], cwd: Path | str, env: dict[str, str]) -> str:
    """The scene files through xform (inline commands run from `cwd`), concatenated."""
    files = [str(f) for f in files]
    p = run_xform(files, cwd, env)
    if p.returncode != 0:
        raise PlanError(f"xform {' '.join(files)} (in {cwd}) failed ({p.returncode}): "
                        f"{radiance_error(p.stderr)}")
    return p.stdout


def _xform_files(words: list[str], cwd: Path) -> list[str]:
    """The scene files an `xform ...` command reads: its words that name a file in `cwd`
    (not an option, nor an option's value that happens to be one)."""
    return [w for w in words[1:] if not w.startswith("-") and (cwd / w).is_file()]


def inline_commands(files: Iterable[Path | str], cwd: Path | str,
                    depth: int = 4) -> list[dict[str, object]]:
    """Every inline `!command` a scene's files hold, in order: {"file", "line", "command"}
    (continuation lines joined). A command `!xform ... f.rad` also lists f.rad's own (to
    `depth` files deep), as xform runs them too."""
    out: list[dict[str, object]] = []
    cwd = Path(cwd)

    def scan(f: Path | str, level: int) -> None:
        path = Path(f) if Path(f).is_absolute() else cwd / f
        try:
            lines = path.read_text(errors="replace").splitlines()
        except OSError:
            return
        i = 0
        while i < len(lines):
            line, start = lines[i].strip(), i + 1
            while line.endswith("\\") and i + 1 < len(lines):
                i += 1
                line = line[:-1] + " " + lines[i].strip()
            i += 1
            if not line.startswith("!"):
                continue
            out.append({"file": str(f), "line": start, "command": line[1:].strip()})
            words = line[1:].split()
            if words and words[0] == "xform" and level < depth:
                for w in _xform_files(words, cwd):
                    scan(w, level + 1)

    for f in files:
        if str(f).startswith("!"):               # a command given as oconv's argument
            out.append({"file": "(oconv's arguments)", "line": 0, "command": str(f)[1:]})
            words = str(f)[1:].split()
            if words and words[0] == "xform" and depth > 0:
                for w in _xform_files(words, cwd):
                    scan(w, 1)
            continue
        scan(f, 0)
    return out
