"""Every command the docs show runs as written (issue 22).

The commands are read from the shell code blocks of every Markdown file of the project
(fenced ``` blocks tagged sh/bash/shell/console or untagged, and indented blocks) and from
inline code spans that start with `make `, `.venv/bin/` or `sudo `. Each is checked as far
as it can be without doing its work:

- `snakemake …`: run as written with `--dry-run` (and `-s <root>/Snakefile`) put first, in a
  scratch directory where the relative paths it names (config/, profiles/) are links to
  the project's; so a target swallowed by `--configfile` fails here as it fails a user;
- `make …`: run as written with `-n`, from the project's root;
- a Python script (`.venv/bin/python bin/x.py …`, `python3 fuzz/x.py`): `--help` when it
  parses its arguments with argparse, else it must compile;
- a shell script run directly (`bin/slurm-local status`): `bash -n`, and its usage
  (`--help`) must name the subcommand the docs give; `sh x.sh …`: `sh -n`;
- root or SLURM only (`sudo …`, `sinfo`, `export …`): the program exists, syntax only;
- anything else (Radiance's `oconv`, `cd dir`): the program is on PATH (Radiance's bin/,
  .venv/bin/, build/bin/) or the directory exists.

Every command must also pass `bash -n`. A command inside `$(…)` is checked as one of its own.
"""
from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest

from radpano import radenv
from conftest import ROOT, radiance_or_skip

VENV_BIN = ROOT / ".venv" / "bin"
SKIP_DIRS = {"build", "results", "corpus", "regressions", "artifacts", "__pycache__",
             "node_modules"}
SHELL_TAGS = {"", "sh", "bash", "shell", "console"}
INLINE_PREFIXES = ("make ", ".venv/bin/", "sudo ")
SYNTAX_ONLY = {"sinfo", "squeue", "sbatch", "scancel", "scontrol", "sacct", "srun", "export"}
CONTROL = {"&&", "||", ";", "|", "&"}
REDIRECT = re.compile(r"^\d*(>>?|<)&?$")
SUBST = re.compile(r"\$\(([^()]*)\)")
FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})\s*([\w+-]*)")
INLINE = re.compile(r"(?<!`)`([^`\n]+)`(?!`)")
TIMEOUT = 120          # s for one check; a dry run takes a few seconds


@dataclass(frozen=True)
class DocCommand:
    doc: str           # the Markdown file, relative to the root
    line: int          # 1-based line where the command starts
    text: str          # the command as written, comment removed, continuations joined

    @property
    def id(self) -> str:
        return f"{self.doc}:{self.line}"


# --- reading the docs ------------------------------------------------------------------

def doc_files(root: Path = ROOT) -> list[Path]:
    """Every Markdown file of the project (hidden, build and data folders left out)."""
    found: list[Path] = []
    for top, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if not d.startswith(".") and d not in SKIP_DIRS)
        found += [Path(top) / f for f in sorted(files) if f.endswith(".md")]
    return found


def shell_blocks(text: str) -> list[tuple[int, list[str]]]:
    """(first line number, lines) of each shell code block: fenced or indented."""
    blocks: list[tuple[int, list[str]]] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m:
            end = next((j for j in range(i + 1, len(lines))
                        if lines[j].strip().startswith(m.group(1))), len(lines))
            if m.group(2).lower() in SHELL_TAGS:
                blocks.append((i + 2, lines[i + 1:end]))
            i = end + 1
        elif lines[i].startswith(("    ", "\t")) and (i == 0 or not lines[i - 1].strip()):
            end = i
            while end < len(lines) and (lines[end].startswith(("    ", "\t"))
                                        or not lines[end].strip()):
                end += 1
            blocks.append((i + 1, [ln[4:] if ln.startswith("    ") else ln[1:]
                                   for ln in lines[i:end]]))
            i = end
        else:
            i += 1
    return blocks


def inline_commands(text: str) -> list[tuple[int, str]]:
    """(line number, text) of the inline code spans that are commands, outside blocks."""
    fenced = {n for start, block in shell_blocks(text) for n in range(start, start + len(block))}
    out: list[tuple[int, str]] = []
    in_fence = False
    for n, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line):
            in_fence = not in_fence
            continue
        if in_fence or n in fenced:
            continue
        out += [(n, m.group(1)) for m in INLINE.finditer(line)
                if m.group(1).startswith(INLINE_PREFIXES)]
    return out


def strip_comment(line: str) -> str:
    """The line without a shell comment (a # at a word's start, outside quotes)."""
    quote = ""
    for k, ch in enumerate(line):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (k == 0 or line[k - 1].isspace()):
            return line[:k].rstrip()
    return line.rstrip()


def block_commands(start: int, lines: list[str]) -> list[tuple[int, str]]:
    """(line number, command) of a block: comments removed, `\\` continuations joined."""
    out: list[tuple[int, str]] = []
    pending, first = "", start
    for n, raw in enumerate(lines, start):
        line = strip_comment(raw.removeprefix("$ ") if not pending else raw.lstrip())
        if not pending:
            first = n
        if line.endswith("\\"):
            pending += line[:-1].rstrip() + " "
            continue
        text = (pending + line).strip()
        pending = ""
        if text:
            out.append((first, text))
    return out


def doc_commands(root: Path = ROOT) -> list[DocCommand]:
    """Every command of every doc, each text once (its first place)."""
    seen: dict[str, DocCommand] = {}
    for path in doc_files(root):
        text = path.read_text(encoding="utf-8")
        rel = str(path.relative_to(root))
        found = [c for s, b in shell_blocks(text) for c in block_commands(s, b)]
        for n, cmd in found + inline_commands(text):
            seen.setdefault(cmd, DocCommand(rel, n, cmd))
    return list(seen.values())


# --- splitting a command line ----------------------------------------------------------

def substitutions(text: str) -> tuple[str, list[str]]:
    """The text with each `$(…)` replaced by a word, and the commands that were inside."""
    inner = SUBST.findall(text)
    return SUBST.sub("SUBST", text), inner


def simple_commands(text: str) -> list[list[str]]:
    """The words of each simple command of a line (split at && || ; | &, no redirections)."""
    lex = shlex.shlex(text, posix=True, punctuation_chars=True)
    lex.whitespace_split = True
    cmds: list[list[str]] = [[]]
    skip_next = False
    for tok in lex:
        if skip_next:
            skip_next = False
        elif tok in CONTROL:
            cmds.append([])
        elif REDIRECT.match(tok):
            skip_next = True
        else:
            cmds[-1].append(tok)
    words = (drop_assignments(c) for c in cmds)
    return [w for w in words if w]


def drop_assignments(words: list[str]) -> list[str]:
    """The words after the leading VAR=value assignments of a simple command."""
    k = 0
    while k < len(words) and re.match(r"^[A-Za-z_]\w*=", words[k]):
        k += 1
    return words[k:]


# --- the checks ------------------------------------------------------------------------

def run(cmd: list[str], cwd: Path, what: str) -> subprocess.CompletedProcess:
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT)
    assert p.returncode == 0, (f"{what}: `{shlex.join(cmd)}` exited {p.returncode}:\n"
                               f"{(p.stdout + p.stderr)[-3000:]}")
    return p


def search_path() -> str:
    """PATH as a user of the project has it: .venv/bin, build/bin, Radiance's bin/ first."""
    rad = radenv.radiance_env("pyradiance")["PATH"]
    return os.pathsep.join([str(VENV_BIN), str(ROOT / "build" / "bin"), rad])


def resolve(prog: str) -> Path:
    """A program as the docs name it: a path relative to the root, or on the PATH."""
    if "/" in prog:
        path = ROOT / prog
        assert path.is_file(), f"{prog}: no such file"
        return path
    found = shutil.which(prog, path=search_path())
    assert found, f"{prog}: not found on PATH ({search_path()})"
    return Path(found)


def link_named_paths(words: list[str], scratch: Path) -> None:
    """Link into the scratch directory the project's top-level entries the words name."""
    for word in words:
        # --option=value and snakemake's --config key=value both name value
        value = word.split("=", 1)[1] if "=" in word else word
        if value.startswith("-") or not value or not (ROOT / value).exists():
            continue
        top = Path(value).parts[0]
        if not (scratch / top).exists():
            (scratch / top).symlink_to(ROOT / top)


REPORT_FIGURES = ("accuracy.png", "lighting.png", "figure8.png")


def check_snakemake(words: list[str], scratch: Path) -> None:
    """A dry run as written. A `--report FILE` command cannot write its report from a dry
    run (the report reads the outputs): its targets are dry-run without it, and their
    jobs must make the studies' figures, or the report would come out without them (a
    bare `snakemake --report` reports `all`'s outputs only)."""
    args = list(words[1:])
    report = "--report" in args
    if report:
        i = args.index("--report")
        del args[i:i + 2]
    link_named_paths(args, scratch)
    exe = str(resolve(words[0]))
    p = run([exe, "--dry-run", "-s", str(ROOT / "Snakefile"), *args], scratch,
            "snakemake dry run")
    if report:
        missing = [f for f in REPORT_FIGURES if f not in p.stdout + p.stderr]
        assert not missing, (f"`{' '.join(words)}`: its targets make no {missing}: the "
                             "report would not show the studies")


def check_make(words: list[str]) -> None:
    run(["make", "-n", *words[1:]], ROOT, "make -n")


def uses_argparse(script: Path) -> bool:
    return re.search(r"^\s*import argparse|^\s*from argparse ", script.read_text(),
                     re.M) is not None


def check_python(interpreter: Path, args: list[str]) -> None:
    if args[:1] == ["-m"]:                    # python -m MODULE ...: the module must answer --help
        assert len(args) > 1, f"{interpreter.name} -m without a module"
        p = run([str(interpreter), "-m", args[1], "--help"], ROOT, "--help")
        assert "usage" in p.stdout.lower(), f"-m {args[1]} --help printed no usage:\n{p.stdout}"
        return
    script = [a for a in args if not a.startswith("-")]
    assert script, f"{interpreter.name} without a script: {args}"
    path = ROOT / script[0]
    assert path.is_file(), f"{script[0]}: no such file"
    if uses_argparse(path):
        p = run([str(interpreter), str(path), "--help"], ROOT, "--help")
        assert "usage" in p.stdout.lower(), f"{script[0]} --help printed no usage:\n{p.stdout}"
    else:
        compile(path.read_text(encoding="utf-8"), str(path), "exec")


def is_project_file(path: Path) -> bool:
    """A file of the project's own (not in .venv/ or build/)."""
    if not path.is_relative_to(ROOT):
        return False
    parts = path.relative_to(ROOT).parts
    return not any(p.startswith(".") or p in SKIP_DIRS for p in parts)


def is_python(path: Path) -> bool:
    if path.name.startswith("python"):
        return True
    first = path.read_bytes()[:100].split(b"\n", 1)[0]
    return path.suffix == ".py" or (first.startswith(b"#!") and b"python" in first)


def check_shell_syntax(shell: str, script: Path) -> None:
    run([shell, "-n", str(script)], ROOT, f"{shell} -n")


def check_script(path: Path, args: list[str]) -> None:
    """A project script run directly: its syntax, and its usage names the subcommand."""
    if is_python(path):
        check_python(VENV_BIN / "python", [str(path.relative_to(ROOT)), *args])
        return
    check_shell_syntax("bash", path)
    p = subprocess.run([str(path), "--help"], cwd=ROOT, capture_output=True, text=True,
                       timeout=TIMEOUT)
    usage = p.stdout + p.stderr
    assert "usage" in usage.lower(), f"{path.name} --help printed no usage:\n{usage}"
    forms = re.sub(r"\([^)]*\)", "", usage)          # without its remarks in parentheses
    for word in (a for a in args[:1] if not a.startswith("-")):
        assert re.search(rf"(?<![\w-]){re.escape(word)}(?![\w-])", forms), \
            f"{path.name} {word}: not in its usage:\n{usage}"


def check_root_only(words: list[str]) -> None:
    """sudo / SLURM commands: the program exists and, when it is a script, parses."""
    prog = resolve(words[0]) if words[0] not in SYNTAX_ONLY else None
    if prog is not None and is_project_file(prog):
        if is_python(prog):
            compile(prog.read_text(encoding="utf-8"), str(prog), "exec")
        else:
            check_shell_syntax("bash", prog)


def check_simple(words: list[str], scratch: Path) -> None:
    prog = words[0]
    if prog == "sudo":
        check_root_only(words[1:])
    elif prog in SYNTAX_ONLY:
        return                                   # SLURM's or the shell's: bash -n only
    elif Path(prog).name == "snakemake":
        check_snakemake(words, scratch)
    elif prog == "make":
        check_make(words)
    elif prog == "cd":
        assert (ROOT / words[1]).is_dir(), f"cd {words[1]}: no such directory"
    elif prog in ("sh", "bash"):
        check_shell_syntax(prog, resolve(words[1]))
    else:
        path = resolve(prog)
        if path.name.startswith("python"):
            check_python(path, words[1:])
        elif is_project_file(path):
            check_script(path, words[1:])


def check_command(text: str, scratch: Path) -> None:
    """All the checks of one command line as the docs write it."""
    p = subprocess.run(["bash", "-n", "-c", text], capture_output=True, text=True)
    assert p.returncode == 0, f"bash -n: {p.stderr}"
    line, inner = substitutions(text)
    for sub in inner:
        check_command(sub, scratch)
    for words in simple_commands(line):
        check_simple(words, scratch)


# --- the tests -------------------------------------------------------------------------

COMMANDS = doc_commands()


def _tiered(cmd: DocCommand):
    """A command that names snakemake is checked by a dry run: the workflow tier's."""
    marks = [pytest.mark.workflow] if "snakemake" in cmd.text else []
    return pytest.param(cmd, marks=marks, id=cmd.id)


@pytest.mark.parametrize("cmd", [_tiered(c) for c in COMMANDS])
def test_doc_command_runs_as_written(cmd: DocCommand, tmp_path: Path) -> None:
    if "radiance=source" in cmd.text:
        # the workflow refuses it without the Radiance `make radiance` builds: skipped, as
        # that Radiance's other tests are, where no source was reachable to build it from
        radiance_or_skip("source")
    try:
        check_command(cmd.text, tmp_path)
    except AssertionError as exc:
        raise AssertionError(f"{cmd.id}: `{cmd.text}`\n{exc}") from None


def test_every_shell_block_gives_commands() -> None:
    """The reader finds the README's blocks, each with at least one command."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = shell_blocks(text)
    assert blocks, "README.md: no shell code block found"
    for start, lines in blocks:
        assert block_commands(start, lines), f"README.md:{start}: a block without commands"
    kinds = {Path(simple_commands(c.text)[0][0]).name for c in COMMANDS}
    assert {"snakemake", "make"} <= kinds


def test_reader_on_a_sample() -> None:
    sample = ("text\n\n```sh\nmake a   # a comment\nx \\\n  --y z\n```\n\n```yaml\nk: v\n```\n"
              "\n    sh run.sh 1\n\nsee `make b` and `plan.py`\n")
    got = [c for s, b in shell_blocks(sample) for c in block_commands(s, b)]
    assert got == [(4, "make a"), (5, "x --y z"), (13, "sh run.sh 1")]
    assert inline_commands(sample) == [(15, "make b")]
    assert simple_commands("cd d && oconv -f a.rad > out.oct") == [["cd", "d"],
                                                                   ["oconv", "-f", "a.rad"]]
    assert substitutions("x -c $(python s.py 1) y") == ("x -c SUBST y", ["python s.py 1"])


@pytest.mark.workflow
def test_a_report_without_the_studies_fails(tmp_path: Path) -> None:
    """The check bites: the report command the Snakefile's comment once gave (no target)
    reports `all` only, without the studies' figures."""
    with pytest.raises(AssertionError, match="the report would not show the studies"):
        check_command(".venv/bin/snakemake --report results/report.html", tmp_path)


@pytest.mark.workflow
def test_a_swallowed_target_fails(tmp_path: Path) -> None:
    """The check bites: the README's old paper-size command (issue 22) does not pass."""
    with pytest.raises(AssertionError, match="No such file or directory: 'all'"):
        check_command(".venv/bin/snakemake --cores 8 --configfile config/paper.yaml all",
                      tmp_path)
