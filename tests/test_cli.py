"""The one command-line convention of the nine C tools (tools/cli/cli.h, docs/DESIGN.md):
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
from radpano.testbed import rle_const_row
from pictures import PIX, complete_picture_bytes, const_picture, header, pic20

TOOLS = ["eqrays", "gaussfilt", "devtone", "hdrstack", "rgbecat", "aamark", "aasplat", "pixadd",
         "eq2fish"]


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
    "pixadd": ([], "no ADDITIONS file given"),
    "eq2fish": (["-res", "15"], "-res: 15 is out of range (16..8192)"),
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
    "pixadd": lambda miss, out: ["/dev/null", miss],
    "eq2fish": lambda miss, out: [miss],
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
    "pixadd": (["/dev/null"], True),  # ADDITIONS (none), then the picture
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


# ------------------------------------------------ bad option values, a full disk

BAD_OPTIONS = {
    "eqrays": [
        (["-x", "0", "-y", "8"], "-x"), (["-x", "abc", "-y", "8"], "'abc'"),
        (["-x", "8"], "-y H is required"), (["-x", "8", "-y", "7"], "even height"),
        (["-x", "8", "-y", "8", "-j", "3"], "-j"), (["-x", "8", "-y", "8", "-j", "nan"], "-j"),
        (["-x", "8", "-y", "8", "-rows", "5", "3"], "-rows 5 3"),
        (["-x", "8", "-y", "8", "-rows", "0", "9"], "-rows 0 9"),
        (["-x", "8", "-y", "8", "-pole", "80", "70"], "-pole"),
        (["-x", "8", "-y", "8", "-vp", "1", "2"], "-vp Z"),
        (["-x", "8", "-y", "8", "-seed", "-1"], "-seed"),
        (["-x", "8", "-y", "8", "-frobnicate"], "-frobnicate"),
        (["-x", "2000000", "-y", "8"], "-x"),
    ],
    "gaussfilt": [
        (["-x", "/0", "IN"], "-x"), (["-x", "/abc", "IN"], "'abc'"), (["-x", "0", "IN"], "-x"),
        (["-r", "-1", "IN"], "-r"), (["-r", "x", "IN"], "-r"), (["-r", "1e9", "IN"], "-r"),
        (["-e", "0", "IN"], "-e"), (["-stack", "0", "IN"], "-stack"),
        (["-stack", "3", "IN"], "-stack 3"), (["-y", "3", "-stack", "2", "IN"], "-y 3"),
        (["-t", "0", "IN"], "-t"), (["-compat", "-wrap", "IN"], "-wrap"),
        (["-x", "/100", "IN"], "output pixels"), (["IN", "IN"], "more than one input"),
        (["-q", "IN"], "-q"), (["-x"], "-x"),
    ],
    "devtone": [
        (["-g", "x", "IN", "OUT"], "-g"), (["-d", "", "IN", "OUT"], "-d"),
        (["-p", "1", "2", "3", "IN", "OUT"], "-p"),
        (["-p", "2", "0.3", "0.3", "0.6", "0.15", "0.06", "0.33", "0.33", "IN", "OUT"], "-p"),
        (["-stack", "0", "-w", "IN", "OUT"], "-stack"), (["-threads", "99", "IN", "OUT"],
                                                         "-threads"),
        (["-compat", "-w", "IN", "OUT"], "-compat"), ([], "output TIFF"),
        (["-w", "-stack", "3", "IN", "OUT"], "-stack 3"), (["-q", "IN", "OUT"], "-q"),
    ],
    "hdrstack": [
        ([], "no tiles"), (["-x", "IN"], "-x"), (["IN", "NARROW"], "width"),
        (["IN", "BRIGHT"], "EXPOSURE"), (["IN", "nosuch.hdr"], "nosuch.hdr"),
    ],
}


@pytest.mark.parametrize("name,idx", [(n, i) for n, cases in BAD_OPTIONS.items()
                                      for i in range(len(cases))])
def test_bad_options(tmp_path, rad_env, name, idx):
    args, needle = BAD_OPTIONS[name][idx]
    pic = pic20(tmp_path)
    (tmp_path / "narrow.hdr").write_bytes(const_picture(10, 4, PIX))
    (tmp_path / "bright.hdr").write_bytes(header(20, 1, ["EXPOSURE=4"]) + rle_const_row(20, PIX))
    out = tmp_path / "out.tif"
    subst = {"IN": str(pic), "OUT": str(out), "NARROW": str(tmp_path / "narrow.hdr"),
             "BRIGHT": str(tmp_path / "bright.hdr")}
    cmd = [tool(name), *[subst.get(a, a) for a in args]]
    p = run(cmd, env=rad_env, check=False, cwd=tmp_path)
    err = p.stderr.decode(errors="replace")
    assert p.returncode != 0, err
    assert err.startswith(f"{name}: ") or err.startswith("usage:"), err
    first = err.splitlines()[0]
    assert needle in first, f"'{needle}' not in the first line: {err}"
    if name == "devtone":
        assert not out.exists() and not list(tmp_path.glob("out.tif.tmp*"))
    else:
        assert not complete_picture_bytes(p.stdout, tmp_path, rad_env), "output after an error"
    if name == "eqrays":
        assert p.stdout == b"", "eqrays wrote rays before failing"


@pytest.mark.parametrize("name", ["eqrays", "gaussfilt", "hdrstack", "rgbecat", "pixadd"])
def test_full_disk_is_one_clear_message(tmp_path, rad_env, name, request):
    """Output onto a full device (/dev/full): exit 1 with one line naming the write."""
    pic = pic20(tmp_path)
    args = {"eqrays": ["-x", "64", "-y", "32"], "gaussfilt": ["-x", "/2", "-y", "/2", str(pic)],
            "hdrstack": [str(pic), str(pic)], "rgbecat": [str(pic)],
            "pixadd": ["/dev/null", str(pic)]}[name]
    with open("/dev/full", "wb") as full:
        p = subprocess.run([tool(name), *args], env=rad_env, stdout=full,
                           stderr=subprocess.PIPE)
    err = p.stderr.decode(errors="replace")
    assert p.returncode == 1, err
    assert err.count("\n") == 1 and err.startswith(f"{name}: ") and "write error" in err, err
