"""Hardening (issue 9): bad input fails cleanly, numbers stay exact on hard pictures, the
fuzzers' findings stay fixed, a killed workflow resumes.

Malformed input: every picture reader (rgbecat, hdrstack, gaussfilt, devtone) on the same
broken files, each expected to print one line `tool: message` naming the problem, exit
non-zero and leave no output that looks complete; every tool's bad option values. Absurd
sizes run the plain build under an address-space limit (a tool that tried to allocate
what the header claims would fail there; sanitizer builds cannot run under one).
Numerical properties are checked on the tools' own output bytes. Known findings that
are not fixed yet are strict xfails naming the finding (fuzz/README.md): fixing one
turns its test into an XPASS failure, the signal to drop the marker.
"""
from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

import hdrio
from conftest import BIN, PLAIN_BIN, ROOT, run, tool
from wfutil import SNAKEMAKE, TINY, merged, smk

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


def rle_line(w: int, comps: list[bytes]) -> bytes:
    return bytes([2, 2, w >> 8, w & 255]) + b"".join(comps)


def rle_const_row(w: int, pixel: bytes) -> bytes:
    """One new-style RLE scanline of w equal pixels (runs of at most 127)."""
    comp = []
    for c in range(4):
        out, left = bytearray(), w
        while left:
            n = min(127, left)
            if n >= 2:
                out += bytes([128 + n, pixel[c]])
            else:
                out += bytes([1, pixel[c]])
            left -= n
        comp.append(bytes(out))
    return rle_line(w, comp)


def const_picture(w: int, h: int, pixel: bytes) -> bytes:
    if 8 <= w <= 32767:
        return header(w, h) + rle_const_row(w, pixel) * h
    return header(w, h) + pixel * (w * h)


def to_rgbe(rgb: np.ndarray) -> np.ndarray:
    """Radiance's encoding (RADIANCE_SPEC.md §A) of an H×W×3 float picture."""
    rgb = np.asarray(rgb, dtype=np.float64)
    m = rgb.max(axis=-1)
    ok = m > 1e-32
    f, e = np.frexp(np.where(ok, m, 1.0))
    s = np.where(ok, f * 256.0 / np.where(ok, m, 1.0), 0.0)
    out = np.zeros(rgb.shape[:-1] + (4,), np.uint8)
    for c in range(3):
        out[..., c] = np.where(ok & (rgb[..., c] > 0), rgb[..., c] * s, 0).astype(np.uint8)
    out[..., 3] = np.where(ok, e + 128, 0).astype(np.uint8)
    return out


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


@pytest.mark.xfail(strict=True, reason="finding F3: a directory reads as 'empty file' "
                   "(rgbe_open does not check ferror/EISDIR)")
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
def test_absurd_size_refused_without_allocating(tmp_path, rad_env, name, case, request):
    if name in ("devtone", "rgbecat"):
        request.applymarker(pytest.mark.xfail(
            strict=True, reason=f"finding F4: {name} allocates W x H x 4 bytes from the "
            "header's claim before reading a scanline"))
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
        (["-x", "8", "-y", "8", "-compat", "-pole", "60", "75"], "-pole"),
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
        (["-compat", "-w", "IN", "OUT"], "-compat"), (["IN"], "output TIFF"),
        (["-w", "-stack", "3", "IN", "OUT"], "-stack 3"), (["-q", "IN", "OUT"], "-q"),
    ],
    "hdrstack": [
        ([], "usage"), (["-x", "IN"], "usage"), (["IN", "NARROW"], "width"),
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
    format is toolmain.h's: argv tokens split by newlines, a NUL, the picture."""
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


@pytest.mark.xfail(strict=True, reason="finding F1: a header line starting with a NUL byte "
                   "is kept as an empty line, which ends the copied header")
def test_nul_in_header_is_refused_or_copied_readably(tmp_path, rad_env):
    pic = tmp_path / "nul.hdr"
    pic.write_bytes(b"#?RADIANCE\n\0\0junk\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 3\n" + PIX * 3)
    p = run([tool("rgbecat"), str(pic)], env=rad_env, check=False)
    if p.returncode == 0:      # accepted: then the copy must read again
        assert complete_picture_bytes(p.stdout, tmp_path, rad_env)
    else:
        assert b"NUL" in p.stderr or b"nul" in p.stderr


@pytest.mark.xfail(strict=True, reason="finding F2: rgbe_from_float(+inf) is undefined "
                   "(frexp(inf), inf*0 cast to unsigned char); -compat's float sums of "
                   "near-overflow pixels give black (0,0,0,128), as pfilt's do")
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
