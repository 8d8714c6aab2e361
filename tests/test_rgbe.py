"""The C RGBE library (through its driver rgbecat) against Radiance's own pvalue and pfilt."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import PLAIN_BIN, read_hdr, run, tool, write_hdr
from radpano.testbed import rle_const_row, rle_line
from pictures import (GOOD20, PIX, READERS, assert_clean_failure, complete_picture_bytes, header,
                      read_with, tiff_pixels)


def asym_picture(h: int, w: int, seed: int = 0) -> np.ndarray:
    """An asymmetric picture with runs (for RLE) and noise (for literals)."""
    rng = np.random.default_rng(seed)
    img = rng.random((h, w, 3)) * np.array([1.0, 3.0, 0.2])
    img[:, : w // 3] = [0.5, 0.25, 2.0]          # a run in every component
    img[h // 2:, -2:] = 0                         # black corner
    img[0, 0] = [40.0, 1e-3, 7.0]                  # an odd pixel where flips would show
    return img


def rgbecat(args, env, **kw):
    return run([tool("rgbecat"), *args], env=env, **kw)


@pytest.mark.parametrize("w,h", [(5, 3), (16, 4), (17, 5), (64, 7), (300, 2)])
def test_decode_matches_pvalue(tmp_path, rad_env, w, h):
    src = tmp_path / "in.hdr"
    write_hdr(src, asym_picture(h, w), rad_env)
    ours = np.loadtxt(rgbecat(["-t", str(src)], rad_env).stdout.decode().splitlines())
    theirs = read_hdr(src, rad_env).reshape(-1, 3)
    np.testing.assert_array_equal(ours.astype(np.float32), theirs.astype(np.float32))


@pytest.mark.parametrize("w,h,flat", [(5, 3, False), (17, 5, False), (64, 7, True), (90, 4, False)])
def test_round_trip_through_pvalue(tmp_path, rad_env, w, h, flat):
    src, out = tmp_path / "in.hdr", tmp_path / "out.hdr"
    write_hdr(src, asym_picture(h, w, seed=w), rad_env, ["EXPOSURE=2.5", "SOFTWARE=test"])
    out.write_bytes(rgbecat((["-flat"] if flat else []) + [str(src)], rad_env).stdout)
    np.testing.assert_array_equal(read_hdr(out, rad_env), read_hdr(src, rad_env))
    header = subprocess.run(["getinfo", str(out)], env=rad_env, capture_output=True,
                            text=True, check=True).stdout
    assert "EXPOSURE=2.5" in header and "SOFTWARE=test" in header
    assert "rgbecat" in header                     # our command line is recorded
    if not flat and w >= 17:                       # RLE really compresses the runs
        data = out.read_bytes()
        start = data.index(f"-Y {h} +X {w}\n".encode()) + len(f"-Y {h} +X {w}\n")
        assert data[start:start + 4] == bytes([2, 2, w >> 8, w & 255])
        assert len(data) - start < 4 * w * h


def test_reads_pfilt_and_rtrace_output(tmp_path, rad_env):
    src, filt = tmp_path / "in.hdr", tmp_path / "filt.hdr"
    write_hdr(src, asym_picture(40, 60), rad_env)
    filt.write_bytes(run(["pfilt", "-1", "-x", "/2", "-y", "/2", str(src)], env=rad_env).stdout)
    ours = np.loadtxt(rgbecat(["-t", str(filt)], rad_env).stdout.decode().splitlines())
    np.testing.assert_array_equal(ours.astype(np.float32),
                                  read_hdr(filt, rad_env).reshape(-1, 3).astype(np.float32))
    # rtrace -fac writes flat pixels with a header of its own
    scene = tmp_path / "s.rad"
    scene.write_text("void glow g 0 0 4 1 2 3 0\ng source s 0 0 4 0 0 1 180\n")
    oct_ = tmp_path / "s.oct"
    oct_.write_bytes(run(["oconv", str(scene)], env=rad_env).stdout)
    rays = "".join(f"0 0 0 0 0 {1 if i % 2 else -1}\n" for i in range(6 * 4))
    pic = tmp_path / "rt.hdr"
    pic.write_bytes(run(["rtrace", "-fac", "-x", "6", "-y", "4", str(oct_)], env=rad_env,
                        input=rays.encode()).stdout)
    vals = np.loadtxt(rgbecat(["-t", str(pic)], rad_env).stdout.decode().splitlines())
    assert vals.shape == (24, 3)
    np.testing.assert_allclose(vals[1::2], np.tile([1, 2, 3], (12, 1)), rtol=0.01)
    np.testing.assert_array_equal(vals[0::2], 0)


def test_old_style_rle(tmp_path, rad_env):
    """Flat pixels with (1,1,1,n) repeats, decoded as Radiance decodes them."""
    w = 300
    px = bytes([100, 50, 25, 130])
    body = px + bytes([1, 1, 1, 9])                        # 1 + 9
    body += bytes([1, 1, 1, 1])                            # + (1 << 8) = 256 more → 266
    body += bytes([200, 10, 10, 129]) * 34                 # → 300
    data = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 300\n" + body
    f = tmp_path / "old.hdr"
    f.write_bytes(data)
    ours = np.loadtxt(rgbecat(["-t", str(f)], rad_env).stdout.decode().splitlines())
    theirs = read_hdr(f, rad_env).reshape(-1, 3)
    assert ours.shape == (w, 3)
    np.testing.assert_array_equal(ours.astype(np.float32), theirs.astype(np.float32))
    np.testing.assert_array_equal(ours[265], ours[0])
    assert ours[266][0] != ours[0][0]


def test_old_style_repeat_after_a_literal_restarts_its_count(tmp_path, rad_env):
    """A repeat that follows a literal pixel counts from shift 0 again: (1,1,1,9) after a
    repeat run and a literal is 9 more pixels, not 9 << 16 (Radiance's old-style rule:
    only consecutive repeat pixels make one count, each 8 bits higher)."""
    a, b, c = bytes([100, 50, 25, 130]), bytes([200, 10, 10, 129]), bytes([7, 90, 33, 131])
    body = a + bytes([1, 1, 1, 4])            # columns 0..4: a
    body += bytes([1, 1, 1, 1])               # consecutive: + 1 << 8 = 256 more → 260
    body += b + bytes([1, 1, 1, 9])           # a literal, then a fresh count: 261..270
    body += c + bytes([1, 1, 1, 2]) * 2       # 271, then 2 + (2 << 8) = 514 more: ..785
    body += a * 14                            # 786..799
    w = 800
    f = tmp_path / "old2.hdr"
    f.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 800\n" + body * 2)
    r = rgbecat(["-t", str(f)], rad_env, check=False)
    assert r.returncode == 0, r.stderr.decode()
    ours = np.loadtxt(r.stdout.decode().splitlines())
    theirs = read_hdr(f, rad_env).reshape(-1, 3)
    assert ours.shape == (2 * w, 3)
    np.testing.assert_array_equal(ours.astype(np.float32), theirs.astype(np.float32))
    row = ours[:w]
    assert (row[:261] == row[0]).all() and (row[261:271] == row[261]).all()
    assert (row[271:786] == row[271]).all() and (row[786:] == row[0]).all()
    assert row[261][0] != row[0][0] and row[271][0] != row[261][0]


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(min_value=0, max_value=1.0, allow_subnormal=False, width=32), min_size=3 * 64, max_size=3 * 64),
       st.sampled_from([1e-30, 1e-6, 1.0, 1e6, 1e30]))
def test_encoding_matches_pvalue(rad_env, values, scale):
    """rgbe_from_float gives the bytes Radiance's own encoder gives, for any float."""
    arr = (np.array(values, dtype=np.float64) * scale).astype(np.float32)
    arr = np.minimum(arr, np.float32(1e37))
    data = arr.tobytes()
    # width 16: both write flat scanlines, so the pixel bytes can be compared directly
    ours = rgbecat(["-r", "16", "4"], rad_env, input=data).stdout
    theirs = run(["pvalue", "-r", "-h", "-df", "-y", "4", "+x", "16"], env=rad_env,
                 input=data).stdout
    assert ours[-256:] == theirs[-256:]


def test_header_fields(tmp_path, rad_env):
    f = tmp_path / "p.hdr"
    write_hdr(f, asym_picture(3, 5), rad_env,
              ["EXPOSURE=2", "EXPOSURE=0.25",
               "PRIMARIES=0.7080 0.2920 0.1700 0.7970 0.1310 0.0460 0.3127 0.3290"])
    out = rgbecat(["-i", str(f)], rad_env).stdout.decode().split()
    assert out[:5] == ["5", "3", "0.5", "0", "1"]
    assert [float(x) for x in out[5:13]] == [0.708, 0.292, 0.17, 0.797, 0.131, 0.046, 0.3127,
                                             0.329]
    assert out[13] == "1"


MALFORMED = {
    "empty": (b"", "empty file"),
    "no magic": (b"hello\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 1\n\0\0\0\0", "not a Radiance"),
    "no format": (b"#?RADIANCE\n\n-Y 1 +X 1\n\0\0\0\0", "no FORMAT"),
    "unknown format": (b"#?RADIANCE\nFORMAT=32-bit_rle_cmyk\n\n-Y 1 +X 1\n\0\0\0\0",
                       "unsupported FORMAT"),
    "eof in header": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n", "end of file inside the header"),
    "bad resolution": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Z 2 +X 2\n", "bad resolution"),
    "absurd size": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 999999999 +X 999999999\n",
                    "out of range"),
    "zero size": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 5\n", "out of range"),
    "bad exposure": (b"#?RADIANCE\nEXPOSURE=abc\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 1\n\0\0\0\0",
                     "bad exposure"),
    "truncated flat": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 3\n" + b"\x80\x80\x80\x80" * 4,
                       "unexpected end of file"),
    "truncated rle": (GOOD20 + rle_line(20, [bytes([148, 7])]), "unexpected end of file"),
    "run overruns": (GOOD20 + rle_line(20, [bytes([128 + 21, 7])]), "overruns the scanline"),
    "literal overruns": (GOOD20 + rle_line(20, [bytes([10]) + b"x" * 10, bytes([11]) + b"y" * 11]),
                         "overruns the scanline"),
    "zero count": (GOOD20 + rle_line(20, [bytes([0])]), "is zero"),
    "length mismatch": (GOOD20 + rle_line(19, []), "marker gives length 19"),
    "repeat first": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 3\n\1\1\1\2", "nothing to repeat"),
    "repeat overrun": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 3\n\x80\0\0\x80\1\1\1\x09",
                       "overruns the scanline"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_input_is_one_clear_error(tmp_path, rad_env, case):
    data, msg = MALFORMED[case]
    f = tmp_path / "bad.hdr"
    f.write_bytes(data)
    for args in (["-i", str(f)], [str(f)]):
        p = run([tool("rgbecat"), *args], env=rad_env, check=False)
        err = p.stderr.decode()
        assert p.returncode == 1, err
        assert p.stdout == b"", "nothing may be written for a bad input"
        assert err.startswith("rgbecat: ") and msg in err and err.count("\n") == 1, err


def test_directory_and_orientation(tmp_path, rad_env):
    p = run([tool("rgbecat"), "-i", str(tmp_path)], env=rad_env, check=False)
    assert p.returncode == 1 and p.stderr.decode().startswith("rgbecat: ")
    f = tmp_path / "flip.hdr"
    f.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n+Y 1 +X 2\n" + b"\x80\0\0\x81" * 2)
    info = rgbecat(["-i", str(f)], rad_env).stdout.decode().split()
    assert info[:2] == ["2", "1"] and info[-1] == "0"    # parsed, flagged non-standard
    p = run([tool("rgbecat"), str(f)], env=rad_env, check=False)
    assert p.returncode == 1 and b"orientation" in p.stderr and p.stdout == b""


def test_truncation_anywhere_fails(tmp_path, rad_env):
    """Cut a valid RLE picture at every few bytes: always an error, never a crash."""
    src = tmp_path / "in.hdr"
    write_hdr(src, asym_picture(6, 40), rad_env)
    data = src.read_bytes()
    cut = tmp_path / "cut.hdr"
    for n in range(0, len(data) - 1, max(1, len(data) // 60)):
        cut.write_bytes(data[:n])
        p = run([tool("rgbecat"), "-i", str(cut)], env=rad_env, check=False)
        assert p.returncode == 1, (n, p.stderr)
        assert p.stderr.decode().startswith("rgbecat: ")


@pytest.mark.parametrize("w", [17, 40, 300])
def test_rle_writer_matches_radiance_bytes(rad_env, w):
    """Our run-length writer makes the same choices as Radiance's (byte-identical lines)."""
    img = asym_picture(5, w, seed=3).astype(np.float32)
    img[1, 5:9] = img[1, 4]                        # 2..3-byte gaps and long runs
    img[2, ::3] = [1, 1, 1]
    data = img.tobytes()
    ours = rgbecat(["-r", str(w), "5"], rad_env, input=data).stdout
    theirs = run(["pvalue", "-r", "-h", "-df", "-y", "5", "+x", str(w)], env=rad_env,
                 input=data).stdout
    res = f"-Y 5 +X {w}\n".encode()
    assert ours.split(b"\n\n", 1)[1].replace(res, b"", 1) == \
        theirs.split(b"\n\n", 1)[1].split(b"\n", 1)[1]


# ------------------------------------------------------------ command-line convention

@pytest.mark.parametrize("name,args,named", [
    ("rgbecat", ["-q"], "-q"), ("rgbecat", ["-r", "0", "1"], "-r W"),
    ("rgbecat", ["a.hdr", "b.hdr"], "more than one input"),
    ("hdrstack", [], "no tiles"), ("hdrstack", ["-q", "a.hdr"], "-q"),
])
def test_usage_error_exits_2(rad_env, name, args, named):
    p = run([tool(name), *args], env=rad_env, check=False)
    err = p.stderr.decode()
    assert p.returncode == 2 and p.stdout == b"", err
    first, rest = err.split("\n", 1)
    assert first.startswith(f"{name}: ") and named in first, err
    assert rest.startswith(f"usage: {name} "), err


def test_hdrstack_reads_stdin_once(tmp_path, rad_env):
    """"-" is stdin (tests/test_cli.py), which holds one tile: a second "-" is refused."""
    src = tmp_path / "in.hdr"
    write_hdr(src, asym_picture(4, 17), rad_env)
    data = src.read_bytes()
    p = run([tool("hdrstack"), "-", "-"], env=rad_env, input=data, check=False)
    assert p.returncode == 1 and b"'-'" in p.stderr


# ------------------------------------------------ every picture reader on the same broken files
# (rgbecat, hdrstack, gaussfilt, devtone: one line `tool: message` naming the problem,
# non-zero exit, no output that looks complete)

READER_MALFORMED = {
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


@pytest.mark.parametrize("case", sorted(READER_MALFORMED))
@pytest.mark.parametrize("name", READERS)
def test_malformed_picture(tmp_path, rad_env, name, case):
    data, needle = READER_MALFORMED[case]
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


def test_nul_in_header_is_refused_or_copied_readably(tmp_path, rad_env):
    pic = tmp_path / "nul.hdr"
    pic.write_bytes(b"#?RADIANCE\n\0\0junk\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 3\n" + PIX * 3)
    p = run([tool("rgbecat"), str(pic)], env=rad_env, check=False)
    if p.returncode == 0:      # accepted: then the copy must read again
        assert complete_picture_bytes(p.stdout, tmp_path, rad_env)
    else:
        assert b"NUL" in p.stderr or b"nul" in p.stderr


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
