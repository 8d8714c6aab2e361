"""The one command-line convention of the seven C tools (tools/cli/cli.h, docs/DESIGN.md):
-help/--help prints the usage on stdout and exits 0; a usage error prints `tool: message`
and the usage on stderr and exits 2; a runtime error prints `tool: message` and exits 1,
leaving no output file; a missing input file or `-` means stdin where a tool reads a
picture."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import run, tool, write_hdr

TOOLS = ["eqrays", "gaussfilt", "devtone", "hdrstack", "rgbecat", "aamark", "aasplat"]


@pytest.mark.parametrize("name", TOOLS)
@pytest.mark.parametrize("flag", ["-help", "--help"])
def test_help_is_the_usage_on_stdout(name, flag, rad_env):
    p = run([tool(name), flag], env=rad_env, check=False)
    assert p.returncode == 0, p.stderr.decode()
    out = p.stdout.decode()
    assert out.startswith(f"usage: {name}"), out
    assert len(out.splitlines()) >= 3, f"{name}'s usage explains nothing:\n{out}"
    assert p.stderr == b""


@pytest.mark.parametrize("name", TOOLS)
def test_a_usage_error_exits_2_with_the_usage_on_stderr(name, rad_env):
    p = run([tool(name), "-no-such-option"], env=rad_env, check=False)
    assert p.returncode == 2, (p.returncode, p.stderr.decode())
    err = p.stderr.decode()
    first = err.splitlines()[0]
    assert first.startswith(f"{name}: ") and "-no-such-option" in first, err
    assert f"usage: {name}" in err
    assert p.stdout == b""


# one option table per command (tools/cli/cli.h): a bad value is worded from it, naming
# the option (and which of its values) and the value as given
BAD_VALUE = {
    "eqrays": (["-x", "8", "-y", "4", "-j", "9"], "-j: '9' is out of range"),
    "gaussfilt": (["-r", "-1"], "-r: '-1' is out of range"),
    "devtone": (["-stack", "0", "o.tif"], "-stack: 0 is out of range (1..64)"),
    "hdrstack": ([], "no tiles given"),
    "rgbecat": (["-r", "0", "1"], "-r W: 0 is out of range"),
    "aamark": (["-x", "4", "-y", "4", "-t", "0", "l", "s"], "-t: '0' is out of range (> 0)"),
    "aasplat": (["-x", "4", "-y", "4", "-r", "20", "l", "s"], "-r: '20' is out of range"),
}


@pytest.mark.parametrize("name", TOOLS)
def test_a_bad_value_names_its_option_and_value(name, rad_env, tmp_path):
    args, needle = BAD_VALUE[name]
    p = run([tool(name), *args], env=rad_env, check=False, cwd=tmp_path)
    assert p.returncode == 2, (p.returncode, p.stderr.decode())
    first = p.stderr.decode().splitlines()[0]
    assert first == f"{name}: {needle}" or first.startswith(f"{name}: {needle}"), first
    # left to right: the error comes before a -help after it
    if args:
        opts = [a for a in args if a not in ("o.tif", "l", "s")]  # the options only
        p = run([tool(name), *opts, "-help"], env=rad_env, check=False, cwd=tmp_path)
        assert p.returncode == 2 and p.stdout == b"", name


# each option's default is declared once, in the table, and the usage prints it from there
DEFAULTS = {
    "eqrays": ("-ipd D", "default 0.06"), "gaussfilt": ("-stack K", "default 1"),
    "devtone": ("-g gamma", "default 2.2"), "aamark": ("-t T", "default 8"),
    "aasplat": ("-r R", "default 0.55"), "rgbecat": ("-r W H", "picture"),
}


@pytest.mark.parametrize("name", sorted(DEFAULTS))
def test_the_usage_shows_each_options_default(name, rad_env):
    opt, default = DEFAULTS[name]
    out = run([tool(name), "-help"], env=rad_env).stdout.decode()
    block = out[out.index(f"  {opt} "):]
    block = block[:block.index("\n  -")] if "\n  -" in block else block
    assert default in block, out


# a runtime error: the named input does not exist (eqrays reads no picture: a tile past
# the picture's last row is refused only once the size is known, so it is a usage error;
# its runtime errors are write errors, checked below)
MISSING = {
    "gaussfilt": lambda miss, out: ["-x", "/2", "-y", "/2", miss],
    "devtone": lambda miss, out: [miss, str(out)],
    "hdrstack": lambda miss, out: [miss, miss],
    "rgbecat": lambda miss, out: [miss],
    "aamark": lambda miss, out: ["-x", "4", "-y", "4", miss, miss],
    "aasplat": lambda miss, out: ["-x", "4", "-y", "4", miss, miss],
}


@pytest.mark.parametrize("name", sorted(MISSING))
def test_a_runtime_error_exits_1_naming_the_file(name, tmp_path, rad_env):
    miss = str(tmp_path / "no-such-picture.hdr")
    out = tmp_path / "out.tif"
    p = run([tool(name), *MISSING[name](miss, out)], env=rad_env, check=False)
    assert p.returncode == 1, (p.returncode, p.stderr.decode())
    err = p.stderr.decode()
    assert err.startswith(f"{name}: ") and miss in err, err
    assert "usage:" not in err
    assert not out.exists()
    assert sorted(x.name for x in tmp_path.iterdir()) == []


def test_eqrays_write_error_exits_1(rad_env):
    # /dev/full: every write fails with ENOSPC
    with open("/dev/full", "wb") as full:
        p = subprocess.run([tool("eqrays"), "-x", "64", "-y", "32", "-vp", "0", "0", "0"],
                           env=rad_env, stdout=full, stderr=subprocess.PIPE)
    assert p.returncode == 1, (p.returncode, p.stderr)
    assert p.stderr.decode().startswith("eqrays: ")


@pytest.fixture()
def picture(tmp_path, rad_env) -> Path:
    rng = np.random.default_rng(5)
    path = tmp_path / "in.hdr"
    write_hdr(path, rng.uniform(0.01, 3.0, (8, 12, 3)), rad_env)
    return path


# the same work with the picture named, as "-" and as no file at all (stdin); devtone's:
# tests/test_devtone.py::test_no_input_file_reads_stdin (its pixels and TIFF tags)
STDIN = {
    "gaussfilt": (["-x", "/2", "-y", "/2", "-r", "0.6"], True),
    "rgbecat": ([], True),
    "hdrstack": ([], False),          # two or more pictures: "-" is one of them
}


def without_command_line(name: str, picture: bytes) -> bytes:
    """A picture less the header line that records the tool's own command line (which
    names the input as it was given)."""
    header, sep, rest = picture.partition(b"\n\n")
    assert sep, "no end of header"
    def records_us(line: bytes) -> bool:
        words = line.split()
        return bool(words) and words[0].rsplit(b"/", 1)[-1] == name.encode()
    kept = [ln for ln in header.split(b"\n") if not records_us(ln)]
    return b"\n".join(kept) + sep + rest


@pytest.mark.parametrize("name", sorted(STDIN))
def test_stdin_is_the_missing_or_dash_input(name, picture, rad_env):
    args, bare = STDIN[name]
    extra = [str(picture)] if name == "hdrstack" else []
    named = run([tool(name), *args, str(picture), *extra], env=rad_env).stdout
    data = picture.read_bytes()
    dash = run([tool(name), *args, "-", *extra], env=rad_env, input=data).stdout
    assert without_command_line(name, dash) == without_command_line(name, named)
    if bare:
        none = run([tool(name), *args], env=rad_env, input=data).stdout
        assert without_command_line(name, none) == without_command_line(name, named)
