"""Hardening (issue 9): bad input fails cleanly, numbers stay exact on hard pictures, the
fuzzers' findings stay fixed, a killed workflow resumes.

Malformed input: every picture reader (rgbecat, hdrstack, gaussfilt, devtone) on the same
broken files, each expected to print one line `tool: message` naming the problem, exit
non-zero and leave no output that looks complete; every tool's bad option values. Absurd
sizes run the plain build under an address-space limit (a tool that tried to allocate
what the header claims would fail there; sanitizer builds cannot run under one).
Numerical properties are checked on the tools' own output bytes. The workflow: a run
killed mid-tiles resumes to the same picture; broken scenes (a missing file, a bad IES
file, geometry oconv rejects, malformed scene.yaml) fail with the problem named and no
partial artifact; the hard-case scenes compile (bin/run_hard.py runs them whole).
Known findings that
are not fixed yet are strict xfails naming the finding (fuzz/README.md): fixing one
turns its test into an XPASS failure, the signal to drop the marker.
"""
from __future__ import annotations

import os
import re
import resource
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from conftest import BIN, PLAIN_BIN, ROOT, run, tool
from fixtures import rle_const_row, rle_line
from wfutil import SNAKEMAKE, kill_when, merged, reap, smk
from radpano.hdrio import to_rgbe

READERS = ["rgbecat", "hdrstack", "gaussfilt", "devtone"]
FUZZ_REGRESSIONS = ROOT / "fuzz" / "regressions"


# ------------------------------------------------------------------ pictures as bytes

def header(w: int, h: int, extra=(), res: str | None = None,
           fmt: str | None = "32-bit_rle_rgbe") -> bytes:
    lines = ["#?RADIANCE", *extra] + ([f"FORMAT={fmt}"] if fmt else []) + [""]
    return ("\n".join(lines) + "\n" + (res or f"-Y {h} +X {w}") + "\n").encode()


def flat_picture(px: np.ndarray, extra=()) -> bytes:
    """H×W×4 RGBE bytes as a flat picture (every pixel normalised: no RLE marker, no
    old-style repeat can be read into it)."""
    h, w, _ = px.shape
    return header(w, h, extra) + np.ascontiguousarray(px, np.uint8).tobytes()


def const_picture(w: int, h: int, pixel: bytes) -> bytes:
    if 8 <= w <= 32767:
        return header(w, h) + rle_const_row(w, pixel) * h
    return header(w, h) + pixel * (w * h)


def decode(px: np.ndarray) -> np.ndarray:
    """RGBE bytes → float64 values, (m + 0.5)·2^(E − 136), E = 0 black."""
    e = px[..., 3].astype(np.int32)
    f = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0)
    return (px[..., :3].astype(np.float64) + 0.5) * f[..., None]


def raw_pixels(path: Path, env) -> tuple[np.ndarray, list[str]]:
    """The exact RGBE bytes of a picture (through rgbecat -flat) and its header lines."""
    out = run([tool("rgbecat"), "-flat", str(path)], env=env).stdout
    head, rest = out.split(b"\n\n", 1)
    res, data = rest.split(b"\n", 1)
    f = res.split()
    h, w = int(f[1]), int(f[3])
    return np.frombuffer(data, np.uint8).reshape(h, w, 4), head.decode().splitlines()


def complete_picture(path: Path, env) -> bool:
    """Whether a file reads as a whole picture with our reader."""
    if not path.exists() or path.stat().st_size == 0:
        return False
    return run([tool("rgbecat"), "-i", str(path)], env=env, check=False).returncode == 0


# ------------------------------------------------------------------ running a reader

def read_with(name: str, pic: Path, tmp: Path, env, bin_dir: Path | None = None,
              limit_mb: int | None = None):
    """Run picture reader `name` on `pic`; returns (process, output path)."""
    exe = str((bin_dir or BIN) / name)
    out = tmp / (f"out_{name}.tif" if name == "devtone" else f"out_{name}.hdr")
    if out.exists():
        out.unlink()
    args = {"rgbecat": [], "hdrstack": [], "gaussfilt": ["-x", "/2", "-y", "/2", "-r", "0.6"],
            "devtone": ["-h", "-s"]}[name]
    cmd = [exe, *args, str(pic)] + ([str(out)] if name == "devtone" else [])

    def limit():
        if limit_mb:
            resource.setrlimit(resource.RLIMIT_AS, (limit_mb << 20, limit_mb << 20))

    if name == "devtone":
        p = subprocess.run(cmd, env=env, capture_output=True, preexec_fn=limit, timeout=60)
    else:
        with open(out, "wb") as fo:
            p = subprocess.run(cmd, env=env, stdout=fo, stderr=subprocess.PIPE,
                               preexec_fn=limit, timeout=60)
    return p, out


def assert_clean_failure(name: str, p, out: Path, needle: str, env, tmp: Path):
    err = p.stderr.decode(errors="replace")
    assert p.returncode != 0, f"{name} exited 0:\n{err}"
    lines = [line for line in err.splitlines() if not line.startswith(f"{name}: note:")]
    assert len(lines) == 1, f"{name}: want one line, got:\n{err}"
    assert lines[0].startswith(f"{name}: "), err
    assert needle.lower() in lines[0].lower(), f"{name}: '{needle}' not in: {err}"
    if name == "devtone":
        assert not out.exists(), "devtone left an output TIFF"
        assert not list(tmp.glob(f"{out.name}.tmp*")), "devtone left its temporary file"
    else:
        assert not complete_picture(out, env), f"{name} wrote a complete-looking picture"


GOOD20 = header(20, 2)
PIX = b"\x90\x80\x70\x81"

MALFORMED = {
    "empty": (b"", "empty file"),
    "no magic": (b"P6\n20 2\n255\n" + b"\0" * 120, "not a Radiance picture"),
    "no FORMAT": (header(3, 1, fmt=None) + PIX * 3, "no FORMAT"),
    "unknown FORMAT": (header(3, 1, fmt="32-bit_rle_cmyk") + PIX * 3, "unsupported FORMAT"),
    "eof in header": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nSOFTWARE=x", "inside the header"),
    "no resolution": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n", "missing resolution"),
    "bad resolution": (header(3, 1, res="-Z 1 +X 3") + PIX * 3, "bad resolution"),
    "bad orientation": (header(3, 1, res="-Y 1 -Y 3") + PIX * 3, "bad resolution"),
    "zero width": (header(0, 1), "out of range"),
    "negative height": (header(3, -2), "out of range"),
    "absurd": (header(3, 1, res="-Y 4000000000 +X 4000000000"), "out of range"),
    "bad exposure": (header(3, 1, ["EXPOSURE=-1"]) + PIX * 3, "bad exposure"),
    "bad primaries": (header(3, 1, ["PRIMARIES=0.64 0.33"]) + PIX * 3, "bad primaries"),
    "truncated flat": (header(3, 2) + PIX * 5, "unexpected end of file"),
    "truncated rle": (GOOD20 + rle_line(20, [bytes([148, 7])]), "unexpected end of file"),
    "run overruns": (GOOD20 + rle_line(20, [bytes([128 + 21, 7])]), "overruns the scanline"),
    "literal overruns": (GOOD20 + rle_line(20, [bytes([10]) + b"x" * 10,
                                                bytes([11]) + b"y" * 11]), "overruns"),
    "zero count": (GOOD20 + rle_line(20, [bytes([0])]), "is zero"),
    "marker length": (GOOD20 + rle_line(19, [b""]), "marker gives length 19"),
    "repeat at start": (header(3, 1) + b"\1\1\1\2" + PIX * 2, "nothing to repeat"),
    "repeat overruns": (header(3, 1) + PIX + b"\1\1\1\x09", "overruns the scanline"),
    "second row cut": (GOOD20 + rle_const_row(20, PIX) + rle_const_row(20, PIX)[:9],
                       "scanline 1"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
@pytest.mark.parametrize("name", READERS)
def test_malformed_picture(tmp_path, rad_env, name, case):
    data, needle = MALFORMED[case]
    pic = tmp_path / "bad.hdr"
    pic.write_bytes(data)
    p, out = read_with(name, pic, tmp_path, rad_env)
    assert_clean_failure(name, p, out, needle, rad_env, tmp_path)


@pytest.mark.parametrize("name", READERS)
def test_missing_file(tmp_path, rad_env, name):
    p, out = read_with(name, tmp_path / "nosuch.hdr", tmp_path, rad_env)
    assert_clean_failure(name, p, out, "nosuch.hdr", rad_env, tmp_path)


@pytest.mark.parametrize("name", READERS)
def test_directory_fails(tmp_path, rad_env, name):
    d = tmp_path / "adir.hdr"
    d.mkdir()
    p, out = read_with(name, d, tmp_path, rad_env)
    assert_clean_failure(name, p, out, "adir.hdr", rad_env, tmp_path)


def test_directory_is_named_a_directory(tmp_path, rad_env):
    d = tmp_path / "adir.hdr"
    d.mkdir()
    p, out = read_with("rgbecat", d, tmp_path, rad_env)
    assert_clean_failure("rgbecat", p, out, "a directory", rad_env, tmp_path)


# Sizes inside RGBE_MAX_DIM whose pixels would need far more memory than the limit: the
# data ends after the header, so a tool that only holds what it has read fails on the
# missing scanlines; one that allocates the claim first fails for memory.
ABSURD = {"100000 x 100000": header(100000, 100000),
          "30000 x 30000, one row": header(30000, 30000) + rle_const_row(30000, PIX)}


@pytest.mark.parametrize("case", sorted(ABSURD))
@pytest.mark.parametrize("name", READERS)
def test_absurd_size_refused_without_allocating(tmp_path, rad_env, name, case):
    """A header claiming gigabytes, under a 200 MB address-space limit: the reader fails at
    the missing rows (memory follows the rows read; finding F4 fixed in devtone and
    rgbecat), not for memory."""
    pic = tmp_path / "absurd.hdr"
    pic.write_bytes(ABSURD[case])
    p, out = read_with(name, pic, tmp_path, rad_env, bin_dir=PLAIN_BIN, limit_mb=200)
    assert_clean_failure(name, p, out, "end of file", rad_env, tmp_path)
    assert b"out of memory" not in p.stderr


@pytest.mark.parametrize("name", ["hdrstack", "gaussfilt", "devtone"])
def test_absurd_size_is_still_one_clear_message(tmp_path, rad_env, name):
    """Whatever the strategy, a 100000² claim ends in one line naming the size."""
    pic = tmp_path / "absurd.hdr"
    pic.write_bytes(ABSURD["100000 x 100000"])
    p, out = read_with(name, pic, tmp_path, rad_env, bin_dir=PLAIN_BIN, limit_mb=200)
    assert_clean_failure(name, p, out, "100000", rad_env, tmp_path)


# ------------------------------------------------------------------ bad option values

def pic20(tmp: Path) -> Path:
    f = tmp / "in.hdr"
    f.write_bytes(const_picture(20, 4, PIX))
    return f


BAD_OPTIONS = {
    "eqrays": [
        (["-x", "0", "-y", "8"], "-x"), (["-x", "abc", "-y", "8"], "'abc'"),
        (["-x", "8"], "-y H is required"), (["-x", "8", "-y", "7"], "even height"),
        (["-x", "8", "-y", "8", "-j", "3"], "-j"), (["-x", "8", "-y", "8", "-j", "nan"], "-j"),
        (["-x", "8", "-y", "8", "-rows", "5", "3"], "-rows 5 3"),
        (["-x", "8", "-y", "8", "-rows", "0", "9"], "-rows 0 9"),
        (["-x", "8", "-y", "8", "-pole", "80", "70"], "-pole"),
        (["-x", "8", "-y", "8", "-vp", "1", "2"], "-vp (Z)"),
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


def complete_picture_bytes(data: bytes, tmp: Path, env) -> bool:
    f = tmp / "stdout.hdr"
    f.write_bytes(data)
    return complete_picture(f, env)


# ------------------------------------------------------------------ fuzzer findings

def test_fuzz_regressions_run_clean(tmp_path, rad_env):
    """Every committed crash input, through the harness's command line (argv + picture):
    the sanitizer build of the tool must exit with a message, never crash. The harness
    format is fuzz/README.md's: argv tokens split by newlines, a NUL, the picture."""
    for f in sorted(FUZZ_REGRESSIONS.glob("*")):
        data = f.read_bytes()
        tool_name = f.name.split("-", 1)[0]
        if tool_name == "rgbe":
            pic = tmp_path / "in.hdr"
            pic.write_bytes(data)
            p = run([tool("rgbecat"), "-i", str(pic)], env=rad_env, check=False)
            assert p.returncode in (0, 1) and b"runtime error" not in p.stderr, (f, p.stderr)
            continue
        args, _, picture = data.partition(b"\0")
        (tmp_path / "in.hdr").write_bytes(picture)
        argv = [a for a in args.decode(errors="replace").split("\n") if a]
        argv = [str(tmp_path / "out.tif") if a == "OUT" else a for a in argv]
        p = run([tool(tool_name), *argv], env=rad_env, check=False, cwd=tmp_path)
        assert p.returncode in (0, 1, 2), (f, p.returncode, p.stderr[-2000:])
        assert b"runtime error" not in p.stderr and b"AddressSanitizer" not in p.stderr, \
            (f, p.stderr[-2000:])


def test_nul_in_header_is_refused_or_copied_readably(tmp_path, rad_env):
    pic = tmp_path / "nul.hdr"
    pic.write_bytes(b"#?RADIANCE\n\0\0junk\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 3\n" + PIX * 3)
    p = run([tool("rgbecat"), str(pic)], env=rad_env, check=False)
    if p.returncode == 0:      # accepted: then the copy must read again
        assert complete_picture_bytes(p.stdout, tmp_path, rad_env)
    else:
        assert b"NUL" in p.stderr or b"nul" in p.stderr


def test_compat_overflowing_sum_is_not_black(tmp_path, rad_env):
    pic = tmp_path / "hot.hdr"
    pic.write_bytes(const_picture(20, 3, b"\xff\xff\xff\xff"))
    out = tmp_path / "o.hdr"
    out.write_bytes(run([tool("gaussfilt"), "-compat", "-1", "-x", "/4", "-y", "/1", "-r",
                         "0.6", str(pic)], env=rad_env).stdout)
    px, _ = raw_pixels(out, rad_env)
    assert (px == 255).all(), px[0, :2]


def test_default_overflowing_sum_clamps(tmp_path, rad_env):
    pic = tmp_path / "hot.hdr"
    pic.write_bytes(const_picture(20, 3, b"\xff\xff\xff\xff"))
    out = tmp_path / "o.hdr"
    out.write_bytes(run([tool("gaussfilt"), "-x", "/4", "-y", "/1", "-r", "0.6", str(pic)],
                        env=rad_env).stdout)
    px, _ = raw_pixels(out, rad_env)
    assert (px[..., 3] == 255).all() and (px[..., :3] >= 254).all(), px[0, :2]


# ------------------------------------------------------------------ numerical properties

def gaussfilt(pic: Path, args: list[str], env, tmp: Path, name: str = "o.hdr") -> Path:
    out = tmp / name
    out.write_bytes(run([tool("gaussfilt"), *args, str(pic)], env=env).stdout)
    return out


CONST = b"\x9a\x80\x61\x83"        # an asymmetric colour, E = 131


def test_constant_picture_mean_is_exact(tmp_path, rad_env):
    """2000 × 1000 constant: its mean (box filter to 1 × 1, and to a non-divisible 3 × 7)
    and its Gaussian reductions are the input pixel, byte for byte."""
    pic = tmp_path / "c.hdr"
    pic.write_bytes(const_picture(2000, 1000, CONST))
    for args in (["-x", "1", "-y", "1"], ["-x", "3", "-y", "7"],
                 ["-x", "/3", "-y", "/3", "-r", "0.55", "-wrap", "-stack", "2"]):
        px, _ = raw_pixels(gaussfilt(pic, args, rad_env, tmp_path), rad_env)
        assert (px == np.frombuffer(CONST, np.uint8)).all(), (args, np.unique(px.reshape(-1, 4),
                                                                            axis=0)[:3])


def test_two_value_mean_is_exact_to_quantisation(tmp_path, rad_env):
    """A 2000 × 1000 checkerboard of two very different values (and a bright column):
    the 1 × 1 box mean is the exact mean rounded the way RGBE rounds (truncation)."""
    a, b = np.array([200, 100, 50, 140], np.uint8), np.array([130, 255, 7, 121], np.uint8)
    h, w = 1000, 2000
    px = np.empty((h, w, 4), np.uint8)
    px[0::2, 0::2] = a
    px[1::2, 1::2] = a
    px[0::2, 1::2] = b
    px[1::2, 0::2] = b
    px[:, 17] = [255, 255, 255, 150]
    pic = tmp_path / "two.hdr"
    pic.write_bytes(flat_picture(px))
    exact = decode(px).reshape(-1, 3).astype(np.longdouble).sum(axis=0) / (h * w)
    out, _ = raw_pixels(gaussfilt(pic, ["-x", "1", "-y", "1"], rad_env, tmp_path), rad_env)
    assert (out[0, 0] == to_rgbe(np.array(exact, np.float64)[None, :])[0]).all(), \
        (out[0, 0], exact)


GEOMETRY = [
    # (w, h, args)
    (1, 1, ["-x", "/1", "-y", "/1", "-r", "0.6"]),
    (2, 1, ["-x", "/2", "-y", "/1", "-r", "0.6"]),
    (1, 2, ["-x", "/1", "-y", "/2", "-r", "0.6", "-stack", "2"]),
    (2, 1, ["-x", "/0.5", "-y", "/0.5", "-r", "0.6"]),
    (3, 5, ["-x", "/2", "-y", "/2", "-r", "0.6"]),
    (17, 9, ["-x", "/3", "-y", "/3", "-r", "0.55", "-wrap"]),
    (31, 10, ["-x", "/3", "-y", "/3", "-r", "0.6", "-wrap", "-stack", "2"]),
    (31, 10, ["-x", "/1.7", "-y", "/2.3", "-r", "2"]),
    (31, 10, ["-x", "5", "-y", "3"]),
    (31, 10, ["-x", "/3", "-y", "/3"]),
    (31, 10, ["-x", "/0.3", "-y", "/0.7", "-r", "0.3"]),
    (7, 12, ["-x", "/2", "-y", "/2", "-r", "0.6", "-wrap", "-stack", "4"]),
]


@pytest.mark.parametrize("w,h,args", GEOMETRY)
def test_weights_sum_to_one_on_odd_sizes(tmp_path, rad_env, w, h, args):
    """A constant picture comes out as the same constant whatever the size, factor,
    radius, wrap or stack: the weights of every output pixel sum to 1 (to well within
    half an RGBE mantissa step, 2e-3; fuzz_gaussfilt checks the weight tables themselves
    to 1e-12). Output sizes follow pfilt's (int)(n/N + .5)."""
    pic = tmp_path / "c.hdr"
    pic.write_bytes(const_picture(w, h, CONST))
    px, _ = raw_pixels(gaussfilt(pic, args, rad_env, tmp_path), rad_env)
    xs, ys = args[args.index("-x") + 1], args[args.index("-y") + 1]
    k = int(args[args.index("-stack") + 1]) if "-stack" in args else 1
    want_w = int(w / float(xs[1:]) + 0.5) if xs.startswith("/") else int(xs)
    want_h = k * int(h / k / float(ys[1:]) + 0.5) if ys.startswith("/") else int(ys)
    assert px.shape[:2] == (want_h, want_w)
    assert (px == np.frombuffer(CONST, np.uint8)).all()


def test_too_small_output_is_refused(tmp_path, rad_env):
    pic = tmp_path / "one.hdr"
    pic.write_bytes(const_picture(1, 1, CONST))
    p = run([tool("gaussfilt"), "-x", "/3", "-y", "/3", str(pic)], env=rad_env, check=False)
    assert p.returncode == 1 and b"need at least 1" in p.stderr and p.stdout == b""


def smooth_picture(h: int, w: int, seed: int = 2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    lum = 1 + 0.5 * np.sin(2 * np.pi * x / w) * np.cos(np.pi * y / h) + 0.2 * rng.random((h, w))
    return lum[..., None] * np.array([1.0, 0.8, 0.6])


@pytest.mark.parametrize("args", [["-x", "/3", "-y", "/3"],
                                  ["-x", "/3", "-y", "/3", "-r", "0.6", "-wrap"],
                                  ["-x", "/2", "-y", "/2", "-r", "0.6", "-wrap", "-stack", "2"]])
def test_energy_preserved(tmp_path, rad_env, args):
    """Σ value × pixel area is the same before and after (photometric: no exposure
    change, weights normalised); the smooth picture keeps the edge renormalisation's
    effect far below the tolerance, RGBE truncation is the rest."""
    rgb = smooth_picture(96, 192)
    px = to_rgbe(rgb)
    pic = tmp_path / "s.hdr"
    pic.write_bytes(flat_picture(px))
    out, head = raw_pixels(gaussfilt(pic, args, rad_env, tmp_path), rad_env)
    assert not any(line.startswith("EXPOSURE=") for line in head)
    e_in = decode(px).mean(axis=(0, 1))
    e_out = decode(out).mean(axis=(0, 1))
    assert np.allclose(e_out, e_in, rtol=4e-3), (e_in, e_out)


def test_subnormal_and_overflow_exponents(tmp_path, rad_env):
    """E = 1 pixels (about 1e-41: float subnormals) and E = 255 pixels (1.7e38, near
    float's limit) through every tool: finite, non-negative, nothing wraps around."""
    px = np.zeros((4, 20, 4), np.uint8)
    px[:, :10] = [255, 128, 1, 1]          # E = 1: below 1e-32, black once re-encoded
    px[:, 10:] = [255, 255, 255, 255]      # E = 255: the largest RGBE value
    pic = tmp_path / "ext.hdr"
    pic.write_bytes(flat_picture(px))
    # the library decodes both exactly
    vals = np.array(run([tool("rgbecat"), "-t", str(pic)], env=rad_env).stdout.split(),
                    float).reshape(4, 20, 3)
    assert np.array_equal(vals.astype(np.float32), decode(px).astype(np.float32))
    out, _ = raw_pixels(gaussfilt(pic, ["-x", "/2", "-y", "/2", "-r", "0.6"], rad_env,
                                  tmp_path), rad_env)
    # outputs 0-2 reach no bright input (window 4R = 2.4 output pixels)
    assert (out[:, :3] == 0).all(), "values below 1e-32 encode as black (as Radiance)"
    assert (out[:, 7:, 3] == 255).all() and (out[:, 7:, :3] >= 254).all(), out[0, 7:]
    # the boundary column mixes 1e-41 and 1.7e38: the bright side wins, no overflow
    assert (out[:, 5, 3] == 255).all() and (out[:, 5, :3] > 0).all()
    # stacking keeps them bit for bit
    t = tmp_path / "t.hdr"
    t.write_bytes(run([tool("hdrstack"), str(pic), str(pic)], env=rad_env).stdout)
    st, _ = raw_pixels(t, rad_env)
    assert np.array_equal(st, np.concatenate([px, px]))
    # devtone: the bright half maps to the top, no NaN in the TIFF
    tif = tmp_path / "ext.tif"
    run([tool("devtone"), "-h", "-s", str(pic), str(tif)], env=rad_env)
    img = oiio.ImageBuf(str(tif)).get_pixels(oiio.UINT8)
    assert img.shape == (4, 20, 3) and (img[:, 10:] == img[0, 10]).all() and img[:, 10:].max() == 255


def tiff_pixels(path: Path) -> np.ndarray:
    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return buf.get_pixels(oiio.UINT8)


@pytest.mark.parametrize("flags", [["-h", "-s"], ["-h"], ["-l"], []])
def test_devtone_all_equal_picture(tmp_path, rad_env, flags):
    """An all-equal picture: one output value everywhere, the same for both modes'
    histogram paths (the range is 0: linear mapping), and normtiff's bytes in -compat."""
    pic = tmp_path / "eq.hdr"
    pic.write_bytes(const_picture(24, 12, CONST))
    for compat in ([], ["-compat"]):
        tif = tmp_path / f"eq{len(compat)}.tif"
        run([tool("devtone"), *compat, *flags, str(pic), str(tif)], env=rad_env)
        img = tiff_pixels(tif)
        assert (img == img[0, 0]).all() and 0 < int(img.max()) <= 255, img[0, 0]
    ref = tmp_path / "ref.tif"
    run(["normtiff", *flags, str(pic), str(ref)], env=rad_env)
    assert np.array_equal(tiff_pixels(tmp_path / "eq1.tif"), tiff_pixels(ref))


@pytest.mark.parametrize("hot", [10.0, 1e6])
def test_devtone_one_hot_pixel(tmp_path, rad_env, hot):
    """A uniform room with one pixel `hot` times brighter: the hot pixel is the brightest
    output, every other pixel one value, no NaN, -compat equal to normtiff and the
    default mode within 2 of it. (With a 1e6 glint, normtiff's histogram has two
    populated bins and maps the room, the lowest, to black: so do both modes.)"""
    rgb = np.full((16, 32, 3), 0.5)
    rgb[5, 7] = [0.5 * hot, 0.5 * hot, 0.4 * hot]
    pic = tmp_path / "hot.hdr"
    pic.write_bytes(flat_picture(to_rgbe(rgb)))
    imgs = {}
    for mode, cmd in {"float": [tool("devtone")], "compat": [tool("devtone"), "-compat"],
                      "normtiff": ["normtiff"]}.items():
        tif = tmp_path / f"{mode}.tif"
        run([*cmd, "-h", "-s", str(pic), str(tif)], env=rad_env)
        img = tiff_pixels(tif).astype(int)
        rest = np.delete(img.reshape(-1, 3), 5 * 32 + 7, axis=0)
        assert (rest == rest[0]).all(), mode
        assert img[5, 7].max() == 255 and (img[5, 7] >= rest[0]).all(), mode
        if hot < 100:
            assert rest.min() > 10, (mode, rest[0])
        imgs[mode] = img
    assert np.array_equal(imgs["compat"], imgs["normtiff"])
    assert np.abs(imgs["float"] - imgs["compat"]).max() <= 2


@pytest.mark.parametrize("w,h", [(1, 1), (2, 1), (1, 2), (3, 5)])
def test_devtone_tiny_pictures(tmp_path, rad_env, w, h):
    rgb = smooth_picture(h, w) * 10
    pic = tmp_path / "t.hdr"
    pic.write_bytes(flat_picture(to_rgbe(rgb)))
    for extra in ([], ["-compat"], ["-w"]):
        tif = tmp_path / "t.tif"
        run([tool("devtone"), *extra, "-h", "-s", str(pic), str(tif)], env=rad_env)
        assert tiff_pixels(tif).shape == (h, w, 3)


@pytest.mark.parametrize("w,h,rows", [(2, 2, (0, 1)), (3, 4, (1, 3)), (5, 2, (1, 2))])
def test_eqrays_smallest_pictures(rad_env, w, h, rows):
    """The smallest stereo pictures: every ray finite and unit, tiles concatenate."""
    def rays(*extra):
        out = run([tool("eqrays"), "-x", str(w), "-y", str(h), "-j", "1.2", "-fd", *extra],
                  env=rad_env).stdout
        return np.frombuffer(out, np.float64).reshape(-1, 6)
    whole = rays()
    assert whole.shape == (w * h, 6) and np.isfinite(whole).all()
    assert np.allclose(np.linalg.norm(whole[:, 3:], axis=1), 1, atol=1e-12)
    parts = [rays("-rows", "0", str(rows[0])) if rows[0] else np.zeros((0, 6)),
             rays("-rows", str(rows[0]), str(rows[1])),
             rays("-rows", str(rows[1]), str(h)) if rows[1] < h else np.zeros((0, 6))]
    assert np.array_equal(np.concatenate(parts), whole)


# ------------------------------------------------------------------ kill and resume

KILL_CFG = merged(tiles=6, overture={"factor": 0.25}, output={"width": 48, "height": 48},
                  rtrace={"ab": 1, "ad": 128, "as": 64, "ar": 64},
                  calibration={"enabled": False, "samples": 1})
KILL_TARGET = "results/office/A.hdr"


def pixels_of(path: Path) -> bytes:
    return path.read_bytes().split(b"\n\n", 1)[1]


def test_killed_run_resumes(tmp_path):
    """SIGKILL to snakemake and all its children while some tiles are finished and others
    are rendering; the rerun (with the flag snakemake asks for) completes, renders only
    the unfinished tiles, and its picture equals an uninterrupted run's, byte for byte
    (rtrace -u-: the workflow is reproducible)."""
    ref = tmp_path / "ref"
    p = smk(ref, KILL_CFG, KILL_TARGET)
    assert p.returncode == 0, p.out[-3000:]

    wd = tmp_path / "killed"
    wd.mkdir()
    cfg = wd / "test-config.yaml"
    cfg.write_text((ref / "test-config.yaml").read_text())
    cmd = [SNAKEMAKE, KILL_TARGET, "-s", str(ROOT / "Snakefile"), "-d", str(wd), "--cores",
           "2", "--configfile", str(cfg)]
    bench = wd / "results/office/benchmarks"
    # a private TMPDIR, to see that nothing the killed jobs made is left in it
    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    env = dict(os.environ, TMPDIR=str(tmpdir))
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env=env)
    try:
        deadline = time.time() + 120
        # some tiles finished (two: the first has surely been recorded by then), at least
        # two still to come
        kill_when(proc, lambda: 2 <= len(list(bench.glob("render_A_*.tsv"))) <= 4, deadline)
    finally:
        reap(proc)
    time.sleep(0.2)
    assert not (wd / KILL_TARGET).exists()
    # a tile is finished when snakemake recorded it so: a SIGKILL can land after a tile's
    # benchmark file is written and before snakemake marks the job complete; such a tile
    # is incomplete and rightly rendered again. Ask snakemake which tiles it will render.
    dry = smk(wd, KILL_CFG, KILL_TARGET, extra=("--rerun-incomplete", "-n"), env=env)
    if dry.returncode != 0 and "--unlock" in dry.out:       # a stale lock: what it asks for
        assert smk(wd, KILL_CFG, KILL_TARGET, extra=("--unlock",), env=env).returncode == 0
        dry = smk(wd, KILL_CFG, KILL_TARGET, extra=("--rerun-incomplete", "-n"), env=env)
    assert dry.returncode == 0, dry.out[-3000:]
    planned = {f"render_A_{t}.tsv" for t in re.findall(r"render=A, tile=(\d+)", dry.out)}
    done = {f.name: f.stat().st_mtime_ns for f in bench.glob("render_A_*.tsv")
            if f.name not in planned}
    assert 1 <= len(done) < 6, (done, planned)

    again = smk(wd, KILL_CFG, KILL_TARGET, extra=("--rerun-incomplete",), env=env)
    if again.returncode != 0 and "--unlock" in again.out:   # a stale lock: what it asks for
        assert smk(wd, KILL_CFG, KILL_TARGET, extra=("--unlock",), env=env).returncode == 0
        again = smk(wd, KILL_CFG, KILL_TARGET, extra=("--rerun-incomplete",), env=env)
    assert again.returncode == 0, again.out[-3000:]
    for name, mtime in done.items():       # finished tiles were not rendered again
        assert (bench / name).stat().st_mtime_ns == mtime, name
    assert len([line for line in again.out.splitlines() if "rule render_tile:" in line]) \
        == 6 - len(done), again.out[-3000:]
    assert pixels_of(wd / KILL_TARGET) == pixels_of(ref / KILL_TARGET)
    # the killed tiles' private ambient copies (their trap never ran) are gone too
    assert not list(tmpdir.glob("*.amb")) and not list((wd / "results").rglob("*.amb.*"))
    assert not list((wd / "results/office/tiles").glob("*.amb")), "a tile's ambient copy"


# ------------------------------------------------------------------ broken scenes

@pytest.fixture
def scratch_scene():
    """A copy of the office as scenes/_test_<pid>_<n>/ (the workflow reads scenes next to
    the Snakefile), removed afterwards whatever happens."""
    made: list[Path] = []

    def make(edit) -> str:
        name = f"_test_{os.getpid()}_{len(made)}"
        d = ROOT / "scenes" / name
        made.append(d)
        shutil.copytree(ROOT / "scenes" / "office", d)
        edit(d)
        return name

    yield make
    for d in made:
        shutil.rmtree(d, ignore_errors=True)


def test_scene_naming_a_missing_file(tmp_path, scratch_scene):
    def edit(d: Path):
        y = (d / "scene.yaml").read_text().replace("details.rad]", "details.rad, nosuch.rad]")
        (d / "scene.yaml").write_text(y)
    name = scratch_scene(edit)
    p = smk(tmp_path, merged(scene=name), "all", extra=("-n",))
    assert p.returncode != 0 and "nosuch.rad" in p.out and "does not exist" in p.out, \
        p.out[-2000:]


def test_killed_devtone_leaves_no_file(tmp_path, rad_env):
    """SIGKILL while devtone writes its TIFF: the file it writes has no name until it is
    complete (O_TMPFILE), so nothing is left in the folder, not even a temporary file."""
    pic = tmp_path / "big.hdr"
    pic.write_bytes(const_picture(8000, 8000, PIX))  # 192 MB of TIFF to write
    out = tmp_path / "out.tif"
    proc = subprocess.Popen([str(PLAIN_BIN / "devtone"), "-threads", "1", str(pic), str(out)],
                            env=rad_env, stderr=subprocess.PIPE)
    fd_dir, seen = Path(f"/proc/{proc.pid}/fd"), None
    deadline = time.monotonic() + 60
    while seen is None and proc.poll() is None and time.monotonic() < deadline:
        for fd in list(fd_dir.glob("*")):
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith(str(tmp_path)) and not target.endswith("big.hdr"):
                seen = target
        time.sleep(0.001)
    proc.kill()
    proc.wait()
    assert seen is not None, "devtone finished before its output file was seen open"
    assert "(deleted)" in seen or "#" in seen, f"the file being written has a name: {seen}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.hdr"]


def test_scene_without_luminaire_calibrates_nothing(tmp_path):
    """hard/black_room has no `luminaire:` (lamp.rad is a plain Radiance light): the
    luminaire file is empty and the calibration, though enabled, fits no flux factor."""
    import json
    from radpano.scene import load_scene
    assert load_scene("hard/black_room", ROOT).luminaire is None
    cfg = merged(scene="hard/black_room")
    cfg["calibration"] = {"enabled": True, "samples": 1}
    p = smk(tmp_path, cfg, "results/hard/black_room/calibration.json")
    assert p.returncode == 0, p.out[-3000:]
    res = tmp_path / "results/hard/black_room"
    lum = (res / "scene/luminaires_nominal.rad").read_text()
    assert all(line.startswith("#") for line in lum.splitlines()), lum
    cal = json.loads((res / "calibration.json").read_text())
    assert cal["k"] == 1.0 and cal["enabled"] is False
    assert "no luminaire" in cal["method"]
    # the scene's own source lights the points
    assert all(v > 0 for v in cal["nominal"].values()), cal


def test_scene_luminaire_entry_checked(tmp_path, scratch_scene):
    name = scratch_scene(lambda d: (d / "scene.yaml").write_text(
        (d / "scene.yaml").read_text().replace("positions:", "places:")))
    p = smk(tmp_path, merged(scene=name), "all", extra=("-n",))
    assert p.returncode != 0 and "luminaire needs ies, cct_k and positions" in p.out, \
        p.out[-2000:]


def bad_ies(d: Path):
    (d / "luminaire.ies").write_text("IESNA:LM-63-2002\nTILT=NONE\n1 3500 one 19\n")


def oconv_rejects(d: Path):
    with open(d / "details.rad", "a") as f:
        f.write("\nbroken polygon shard\n0\n0\n9 0 0 0 1 0 0 0 1 0\n")  # no such modifier


@pytest.mark.parametrize("edit,target,rule,log,needles", [
    (bad_ies, "scene/luminaires_nominal.rad", "luminaires", "luminaires_nominal",
     ("ies2rad", "luminaire.ies")),
    (oconv_rejects, "scene/nominal.oct", "octree", "octree_nominal", ("oconv", "broken")),
], ids=["bad IES file", "scene oconv rejects"])
def test_broken_scene_fails_its_rule(tmp_path, scratch_scene, edit, target, rule, log,
                                     needles):
    """The rule that meets the problem fails with one message, no Python traceback, its
    log names it, its output is removed."""
    name = scratch_scene(edit)
    p = smk(tmp_path, merged(scene=name), f"results/{name}/{target}")
    assert p.returncode != 0
    assert f"Error in rule {rule}" in p.out, p.out[-2000:]
    assert "Traceback (most recent call last)" not in p.out, p.out[-3000:]
    text = (tmp_path / f"results/{name}/logs/{log}.log").read_text()
    assert all(n in text for n in needles), text
    assert not (tmp_path / f"results/{name}/{target}").exists(), "a failed job's output survived"


FUZZ_BIN = ROOT / "build" / "fuzz"


@pytest.mark.parametrize("case", sorted(p.name for p in FUZZ_REGRESSIONS.iterdir()))
def test_fuzz_harness_replays_its_regressions(case):
    """Each committed crash input (fuzz/regressions/<harness>-<name>) through its own
    harness (built by `make fuzz-build`, with clang; CI builds them): libFuzzer runs the
    file once and exits 0 when it does not crash."""
    harness = case.split("-", 1)[0]
    exe = FUZZ_BIN / f"fuzz_{harness}"
    if not exe.exists():
        pytest.skip(f"{exe} not built (make fuzz-build, needs clang)")
    p = subprocess.run([str(exe), str(FUZZ_REGRESSIONS / case)], capture_output=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr.decode(errors="replace")[-3000:]


@pytest.mark.parametrize("edit,needle", [
    (lambda y: y + "\n  : [unbalanced\n", "not valid YAML"),
    (lambda y: y + "colour: blue\n", "unknown key(s) colour"),
    (lambda y: y.replace("[3.075, 1.55, 2.995]]", "[3.075, 1.55]]"), "positions"),
])
def test_malformed_scene_description(tmp_path, scratch_scene, edit, needle):
    def apply(d: Path):
        (d / "scene.yaml").write_text(edit((d / "scene.yaml").read_text()))
    name = scratch_scene(apply)
    p = smk(tmp_path, merged(scene=name), "all", extra=("-n",))
    assert p.returncode != 0 and needle in p.out, p.out[-2000:]
    assert "Traceback" not in p.out, "a scene error must be one message, not a traceback"


HARD = sorted(p.parent.name for p in (ROOT / "scenes" / "hard").glob("*/scene.yaml"))


@pytest.mark.parametrize("scene", HARD)
def test_hard_scene_loads_and_compiles(tmp_path, rad_env, scene):
    """Each hard-case scene is a valid scene description whose files oconv accepts
    (bin/run_hard.py runs the whole workflow on them)."""
    from radpano.scene import load_scene
    sc = load_scene(f"hard/{scene}", ROOT)
    p = run(["oconv", "-f", *sc.files], env=rad_env, cwd=sc.dir)
    assert len(p.stdout) > 100, p.stderr


@pytest.mark.parametrize("res", ["+Y 2 +X 3", "-Y 2 -X 3", "+X 3 -Y 2", "-X 3 +Y 2"])
def test_other_orientations(tmp_path, rad_env, res):
    """Legal but unusual resolution lines: the stacking and filtering tools refuse them
    by name (rotate first); devtone maps them as normtiff does (TIFF orientation tag)."""
    pic = tmp_path / "o.hdr"
    pic.write_bytes(header(3, 2, res=res) + PIX * 6)
    for name in ("hdrstack", "gaussfilt", "rgbecat"):
        p, out = read_with(name, pic, tmp_path, rad_env)
        assert_clean_failure(name, p, out, "orientation", rad_env, tmp_path)
    tif = tmp_path / "o.tif"
    run([tool("devtone"), str(pic), str(tif)], env=rad_env)
    assert tiff_pixels(tif).size > 0


@pytest.mark.parametrize("name", ["eqrays", "gaussfilt", "hdrstack", "rgbecat"])
def test_full_disk_is_one_clear_message(tmp_path, rad_env, name, request):
    """Output onto a full device (/dev/full): exit 1 with one line naming the write."""
    pic = pic20(tmp_path)
    args = {"eqrays": ["-x", "64", "-y", "32"], "gaussfilt": ["-x", "/2", "-y", "/2", str(pic)],
            "hdrstack": [str(pic), str(pic)], "rgbecat": [str(pic)]}[name]
    with open("/dev/full", "wb") as full:
        p = subprocess.run([tool(name), *args], env=rad_env, stdout=full,
                           stderr=subprocess.PIPE)
    err = p.stderr.decode(errors="replace")
    assert p.returncode == 1, err
    assert err.count("\n") == 1 and err.startswith(f"{name}: ") and "write error" in err, err
