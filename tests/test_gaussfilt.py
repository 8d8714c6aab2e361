"""gaussfilt: -compat against Radiance's pfilt, default-mode properties, errors, memory.

Pictures are tiny, synthetic and asymmetric (a gradient in x, another in y, different per
channel, plus noise), so flips, transposes and channel swaps show. Radiance's own pvalue
writes the inputs and decodes the outputs (tests/conftest.py).
"""
from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings, strategies as st

import OpenImageIO as oiio

from conftest import read_hdr, run, tool, write_hdr
from pictures import CONST, const_picture, decode, flat_picture, raw_pixels, smooth_picture
from radpano.hdrio import to_rgbe
from radpano.testbed import peak_rss_mib

PLAIN = Path(__file__).resolve().parent.parent / "build" / "bin" / "gaussfilt"


# ------------------------------------------------------------------ helpers

def picture(h: int, w: int, seed: int = 0, hot: bool = False) -> np.ndarray:
    """An asymmetric H×W×3 picture: ramps in x and y that differ per channel, plus noise."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    rgb = np.stack([1 + x / max(w - 1, 1) * 3 + y / max(h - 1, 1),
                    0.5 + y / max(h - 1, 1) * 2,
                    0.2 + (x * y) / max(w * h, 1)], axis=-1)
    rgb *= 0.5 + rng.random((h, w, 3))
    if hot:  # a few pixels far above 100 × the mean: pfilt's pass 1 leaves them out
        rgb[h // 3, w // 4] = [5000.0, 3000.0, 200.0]
        rgb[-1, -1] = [0.0, 0.0, 0.0]
    return rgb


def scanline_kind(path: Path) -> str:
    """'rle' or 'flat', from the first 4 bytes after the resolution line."""
    data = Path(path).read_bytes()
    end = data.index(b"\n\n") + 2
    end = data.index(b"\n", end) + 1
    first = data[end:end + 4]
    return "rle" if first[:2] == b"\x02\x02" and first[2] < 128 else "flat"


def header_lines(path: Path) -> list[str]:
    data = Path(path).read_bytes()
    return data[: data.index(b"\n\n")].decode().splitlines()


def values(path: Path, key: str) -> list[float]:
    """The values of every `key=` header line, in order."""
    return [float(line.split("=", 1)[1]) for line in header_lines(path)
            if line.startswith(key + "=")]


def resolution(path: Path) -> tuple[int, int]:
    data = Path(path).read_bytes()
    start = data.index(b"\n\n") + 2
    line = data[start:data.index(b"\n", start)].split()
    return int(line[1]), int(line[3])  # H, W


def gf(args, env, src=None, **kw):
    return run([tool("gaussfilt"), *args] + ([str(src)] if src else []), env=env, **kw)


def compat_and_pfilt(tmp_path: Path, src: Path, opts: list[str], env) -> tuple[Path, Path]:
    """gaussfilt -compat and pfilt with the same options on src, written beside it:
    (ours, theirs), their pixels checked equal."""
    theirs, ours = tmp_path / "pfilt.hdr", tmp_path / "ours.hdr"
    theirs.write_bytes(run(["pfilt", *opts, str(src)], env=env).stdout)
    ours.write_bytes(gf(["-compat", *opts], env, src).stdout)
    assert np.array_equal(read_hdr(ours, env), read_hdr(theirs, env))
    return ours, theirs


def filt(tmp_path: Path, env, args, rgb, header=None, name="in.hdr"):
    """Write rgb, run gaussfilt args on it, return (output path, decoded output)."""
    src = tmp_path / name
    write_hdr(src, rgb, env, header)
    out = tmp_path / ("out_" + name)
    out.write_bytes(gf(args, env, src).stdout)
    return out, read_hdr(out, env)


def reference(rgb: np.ndarray, n_out_x: int, n_out_y: int, rad: float | None,
              wrap: bool = False, stack: int = 1) -> np.ndarray:
    """The default mode written from its definition, in numpy (double precision).

    Separable; per axis the weight of input i for output o is exp(-rho^2/R^2) with
    rho = (i + .5)·s − (o + .5) output pixels (s = n_out / n_in, divided by s when s > 1),
    for |rho| ≤ 4R (and at least the inputs within one input pixel), normalised over the
    inputs that exist (periodic in x with wrap). Box: the overlap of [i, i+1) with
    [o/s, (o+1)/s). Stacked panels are filtered apart.
    """
    def matrix(n_in, n_out, periodic):
        s = n_out / n_in
        m = np.zeros((n_out, n_in))
        for o in range(n_out):
            if rad is None:
                a, b = o * n_in / n_out, (o + 1) * n_in / n_out
                for i in range(n_in):
                    m[o, i] = max(0.0, min(i + 1, b) - max(i, a))
            else:
                unit = max(1.0, s)
                half = max(4 * rad * unit / s, 1.0)
                cen = (o + .5) * n_in / n_out - .5
                for i in range(math.ceil(cen - half), math.floor(cen + half) + 1):
                    if not periodic and not 0 <= i < n_in:
                        continue
                    rho = ((i + .5) * s - (o + .5)) / unit
                    m[o, i % n_in] += math.exp(-rho * rho / (rad * rad))
            m[o] /= m[o].sum()
        return m

    h, w, _ = rgb.shape
    hp, nyp = h // stack, n_out_y // stack
    mx = matrix(w, n_out_x, wrap)
    my = matrix(hp, nyp, False)
    panels = [np.einsum("oi,ixc->oxc", my, rgb[p * hp:(p + 1) * hp]) for p in range(stack)]
    return np.einsum("xi,oic->oxc", mx, np.concatenate(panels, axis=0))


def rgbe_close(ours: np.ndarray, ref: np.ndarray) -> None:
    """RGBE keeps 8 bits of mantissa relative to a pixel's largest channel: with 2^e the
    power of two above that channel, a channel is stored as floor(v·256 / 2^e) and decoded
    at the middle of its step, so a decoded value is within half a step, 2^(e−9), of the
    value written (a decoded pixel's largest channel has the same e). The filter's own
    float arithmetic adds ~1e-7: allow 1.001 half-steps. (Measured: the errors fill the
    half-step, RMS ≈ 1/√3 of it, as rounding does; a radius 1 % off reaches 1.5–4.)"""
    half = np.ldexp(1.0, np.frexp(ours.max(axis=-1, keepdims=True))[1] - 9)
    step = 1.001 * half
    assert ours.shape == ref.shape
    bad = np.abs(ours - ref) > step
    assert not bad.any(), f"{bad.sum()} values off: ours {ours[bad][:5]}, ref {ref[bad][:5]}"


# ------------------------------------------------------------ -compat == pfilt

COMPAT_SIZES = [(7, 9), (13, 20), (16, 33)]  # flat (W < 17) and RLE inputs, odd sizes


@pytest.mark.parametrize("hw", COMPAT_SIZES, ids=lambda s: f"{s[1]}x{s[0]}")
@pytest.mark.parametrize("factor", ["/2", "/3", "/2.5"])
@pytest.mark.parametrize("radius", [None, ".5", ".55", ".6"], ids=lambda r: f"r{r or 'box'}")
@pytest.mark.parametrize("passes", ["-1", "two-pass"])
def test_compat_equals_pfilt(tmp_path, rad_both, hw, factor, radius, passes):
    h, w = hw
    src = tmp_path / "in.hdr"
    write_hdr(src, picture(h, w, seed=h * w, hot=True), rad_both, ["EXPOSURE=2.5000e+00"])
    assert scanline_kind(src) == ("flat" if w < 17 else "rle")
    opts = ["-x", factor, "-y", factor] + (["-r", radius] if radius else [])
    opts += ["-1"] if passes == "-1" else []
    ours, theirs = compat_and_pfilt(tmp_path, src, opts, rad_both)
    assert resolution(ours) == resolution(theirs)
    for key in ("EXPOSURE", "PIXASPECT"):
        assert values(ours, key) == values(theirs, key), key
    # the input's EXPOSURE is kept; two-pass adds its own
    assert values(ours, "EXPOSURE")[0] == 2.5
    if passes == "two-pass":
        assert len(values(ours, "EXPOSURE")) == 2


@pytest.mark.parametrize("opts", [
    ["-x", "5", "-y", "4", "-r", ".6"],        # absolute sizes
    ["-x", "/2", "-r", ".6", "-e", "2", "-1"],  # only -x; -e factor in one pass
    ["-x", "/3", "-y", "/2", "-e", "+1"],       # f-stops, two-pass, unequal factors
    ["-x", "/1.7", "-y", "/4", "-r", "1.3"],
    ["-x", "/0.5", "-y", "/0.7", "-1"],         # box enlargement
    ["-x", "/1", "-y", "/1", "-r", ".5"],
])
def test_compat_equals_pfilt_more(tmp_path, rad_both, opts):
    src = tmp_path / "in.hdr"
    write_hdr(src, picture(19, 23, seed=5), rad_both)
    ours, theirs = compat_and_pfilt(tmp_path, src, opts, rad_both)
    for key in ("EXPOSURE", "PIXASPECT"):
        assert values(ours, key) == values(theirs, key), key


def test_compat_two_pass_from_pipe_spools(tmp_path, rad_both):
    """Two passes over a pipe (spooled to a temporary file) equal pfilt on the file."""
    src = tmp_path / "in.hdr"
    write_hdr(src, picture(21, 40, seed=9, hot=True), rad_both)
    opts = ["-x", "/3", "-y", "/3", "-r", ".6"]
    theirs = run(["pfilt", *opts, str(src)], env=rad_both).stdout
    piped = run(["sh", "-c", f'cat "{src}" | "{tool("gaussfilt")}" -compat {" ".join(opts)}'],
                env=rad_both).stdout
    (tmp_path / "p.hdr").write_bytes(theirs)
    (tmp_path / "g.hdr").write_bytes(piped)
    assert np.array_equal(read_hdr(tmp_path / "g.hdr", rad_both),
                          read_hdr(tmp_path / "p.hdr", rad_both))
    assert values(tmp_path / "g.hdr", "EXPOSURE") == values(tmp_path / "p.hdr", "EXPOSURE")


@pytest.mark.parametrize("view", [
    "VIEW= -vtc -vp 0 0 0 -vd 1 0 0 -vu 0 0 1 -vh 360 -vv 180",  # pfilt wraps the seam
    "VIEW= -vtc -vh 180",                                        # too narrow: no wrap
    "VIEW= -vth -vh 360",                                        # not cylindrical
])
@pytest.mark.parametrize("opts", [["-1", "-x", "/2", "-y", "/2", "-r", ".6"],
                                  ["-x", "/3", "-y", "/3", "-r", "1"],
                                  ["-x", "/2.5", "-y", "/2"]])
def test_compat_view_wrap(tmp_path, rad_both, view, opts):
    """pfilt filters across the left/right seam only for a >= 360° -vtc VIEW; so do we."""
    rgb = picture(12, 30, seed=4)
    rgb[:, 0] = [10.0, 20.0, 30.0]  # a bright column at the seam shows any wrap
    src = tmp_path / "in.hdr"
    write_hdr(src, rgb, rad_both, [view])
    compat_and_pfilt(tmp_path, src, opts, rad_both)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(h=st.integers(2, 30), w=st.integers(2, 30),
       nx=st.sampled_from(["/1", "/1.5", "/2", "/2.5", "/3", "/4"]),
       ny=st.sampled_from(["/1", "/1.3", "/2", "/3"]),
       rad=st.sampled_from([None, "0.3", "0.5", "0.6", "1", "2"]), one=st.booleans(),
       seed=st.integers(0, 1000))
# found by this test: an exposure of 0.26769499708 that pfilt writes as its float
# (2.6770e-01), not as the double (2.6769e-01)
@example(h=9, w=26, nx="/1", ny="/1", rad=None, one=False, seed=732)
def test_compat_equals_pfilt_random(tmp_path, rad_both, h, w, nx, ny, rad, one, seed):
    # pfilt itself crashes (division by zero) on an empty output
    assume(int(w / float(nx[1:]) + .5) >= 1 and int(h / float(ny[1:]) + .5) >= 1)
    src = tmp_path / "in.hdr"
    write_hdr(src, picture(h, w, seed=seed), rad_both)
    opts = ["-x", nx, "-y", ny] + (["-r", rad] if rad else []) + (["-1"] if one else [])
    ours, theirs = compat_and_pfilt(tmp_path, src, opts, rad_both)
    assert values(ours, "EXPOSURE") == values(theirs, "EXPOSURE")


# ------------------------------------------------------------ default mode

@pytest.mark.parametrize("opts", [
    ["-x", "/3", "-y", "/3", "-r", ".6"],
    ["-x", "/2", "-y", "/2", "-r", ".55", "-stack", "2", "-wrap"],
    ["-x", "/2.5", "-y", "/3"],
    ["-x", "7", "-y", "5", "-r", "2"],
    ["-x", "/0.4", "-y", "/0.75", "-r", ".6", "-wrap"],  # enlargement
])
def test_constant_stays_constant(tmp_path, rad_env, opts):
    """Weights sum to 1: a constant picture comes out bit for bit the same constant,
    and its EXPOSURE (luminance) is carried unchanged."""
    rgb = np.full((18, 24, 3), [1.0, 2.0, 0.25])
    out, got = filt(tmp_path, rad_env, opts, rgb, ["EXPOSURE=4.0000e+00"])
    src_vals = read_hdr(tmp_path / "in.hdr", rad_env)[0, 0]
    assert np.array_equal(got, np.broadcast_to(src_vals, got.shape))
    assert values(out, "EXPOSURE") == [4.0]


@pytest.mark.parametrize("opts,n", [
    (["-x", "/3", "-y", "/3", "-r", ".6"], (10, 13)),
    (["-x", "/2", "-y", "/2", "-r", ".55", "-wrap"], (15, 20)),
    (["-x", "/2.5", "-y", "/3"], (10, 16)),
    (["-x", "/3", "-y", "/2", "-r", ".5", "-stack", "2", "-wrap"], (16, 13)),
    (["-x", "/0.5", "-y", "/0.8", "-r", ".6"], (38, 80)),
    (["-x", "/1", "-y", "/1", "-r", ".3"], (30, 40)),
    (["-x", "/2", "-y", "/2", "-r", ".6", "-stack", "2", "-wrap"], (16, 20)),    # stage C
    (["-x", "/3", "-y", "/3", "-r", ".55", "-stack", "2", "-wrap"], (10, 13)),   # stage E
])
def test_default_matches_reference(tmp_path, rad_env, opts, n):
    """The exact kernel at true offsets, edges renormalised: a numpy reference written from
    the definition (double precision) agrees within RGBE's resolution (half a mantissa
    step)."""
    rgb = picture(30, 40, seed=3)
    _, got = filt(tmp_path, rad_env, opts, rgb)
    src = read_hdr(tmp_path / "in.hdr", rad_env)
    rad = float(opts[opts.index("-r") + 1]) if "-r" in opts else None
    stack = int(opts[opts.index("-stack") + 1]) if "-stack" in opts else 1
    ref = reference(src, n[1], n[0], rad, wrap="-wrap" in opts, stack=stack)
    rgbe_close(got, ref)


def test_mean_luminance_preserved(tmp_path, rad_env):
    """Box with an integer factor that divides the size: every input pixel weighs exactly
    1/N² of one output, so the mean is kept up to RGBE's rounding (each stored value is
    within 1/256 of its pixel's largest channel, unbiased, so it mostly averages out:
    0.1 % on the mean). The Gaussian, renormalised at the top and bottom edges, weighs the
    edge rows a little differently: 0.2 % for this 48×36 picture (measured 0.03 %)."""
    from radpano.hdrio import luminance
    rgb = picture(36, 48, seed=11)
    src_l = None
    for opts, tol in ((["-x", "/3", "-y", "/3"], 0.001),
                      (["-x", "/3", "-y", "/3", "-r", ".6", "-wrap"], 0.002),
                      (["-x", "/2", "-y", "/2", "-r", ".55", "-wrap", "-stack", "2"], 0.002)):
        out, got = filt(tmp_path, rad_env, opts, rgb, ["EXPOSURE=0.5"])
        if src_l is None:
            src_l = luminance(read_hdr(tmp_path / "in.hdr", rad_env), 0.5).mean()
        out_l = luminance(got, math.prod(values(out, "EXPOSURE"))).mean()
        assert abs(out_l / src_l - 1) < tol, (opts, out_l, src_l)


def test_exposure_option_is_photometric(tmp_path, rad_env):
    """-e scales the pixels and records the factor: luminance is unchanged."""
    from radpano.hdrio import luminance
    rgb = picture(12, 18, seed=2)
    out1, a = filt(tmp_path, rad_env, ["-x", "/2", "-y", "/2", "-r", ".6"], rgb, name="a.hdr")
    out2, b = filt(tmp_path, rad_env, ["-x", "/2", "-y", "/2", "-r", ".6", "-e", "+2"], rgb,
                   name="b.hdr")
    assert values(out2, "EXPOSURE") == [4.0]
    np.testing.assert_allclose(luminance(b, 4.0), luminance(a), rtol=1 / 64)


def test_stack_keeps_eyes_apart(tmp_path, rad_env):
    """Over-under with a different constant per eye: -stack 2 keeps both exact; without it
    the rows at the midline mix (pfilt's behaviour the option exists to avoid)."""
    rgb = np.zeros((24, 30, 3))
    rgb[:12] = [4.0, 3.0, 2.0]
    rgb[12:] = [0.5, 0.25, 1.0]
    src_vals = None
    for stacked in (True, False):
        opts = ["-x", "/3", "-y", "/3", "-r", ".6", "-wrap"] + (["-stack", "2"] if stacked
                                                                   else [])
        _, got = filt(tmp_path, rad_env, opts, rgb)
        if src_vals is None:
            src = read_hdr(tmp_path / "in.hdr", rad_env)
            src_vals = src[0, 0], src[-1, 0]
        top, bottom = got[:4], got[4:]
        exact = (np.array_equal(top, np.broadcast_to(src_vals[0], top.shape)) and
                 np.array_equal(bottom, np.broadcast_to(src_vals[1], bottom.shape)))
        assert exact == stacked


def test_stack_panels_independent(tmp_path, rad_env):
    """Changing the bottom panel leaves the filtered top panel untouched, bit for bit."""
    a = picture(20, 24, seed=1)
    b = a.copy()
    b[10:] = picture(10, 24, seed=99) * 7
    opts = ["-x", "/2", "-y", "/2", "-r", "1", "-stack", "2", "-wrap"]
    _, ga = filt(tmp_path, rad_env, opts, a, name="a.hdr")
    _, gb = filt(tmp_path, rad_env, opts, b, name="b.hdr")
    assert np.array_equal(ga[:5], gb[:5])
    assert not np.array_equal(ga[5:], gb[5:])


@pytest.mark.parametrize("n,k", [(2, 6), (3, 9), (2, 2)])
def test_wrap_rotation_equivariance(tmp_path, rad_env, n, k):
    """A picture that is a function of azimuth (and of row), rotated cyclically by k input
    columns, filtered with -wrap, equals the filtered picture rotated by k/N columns."""
    rng = np.random.default_rng(n * 100 + k)
    w, h = 30, 12
    az = rng.random((1, w, 3)) * 5
    rgb = az * (1 + np.arange(h)[:, None, None] / h) + 0.1
    rgb[:, :3] *= 20  # a bright strip at the seam
    opts = ["-x", f"/{n}", "-y", f"/{n}", "-r", ".6", "-wrap"]
    _, g0 = filt(tmp_path, rad_env, opts, rgb, name="a.hdr")
    _, g1 = filt(tmp_path, rad_env, opts, np.roll(rgb, k, axis=1), name="b.hdr")
    assert np.array_equal(g1, np.roll(g0, k // n, axis=1))


def test_no_wrap_far_edge_blind(tmp_path, rad_env):
    """Without -wrap the last column never sees the first; with -wrap it does."""
    rgb = np.zeros((9, 24, 3))
    rgb[:, 0] = [10.0, 20.0, 30.0]
    _, plain = filt(tmp_path, rad_env, ["-x", "/2", "-y", "/1", "-r", "2"], rgb, name="a.hdr")
    _, wrapped = filt(tmp_path, rad_env, ["-x", "/2", "-y", "/1", "-r", "2", "-wrap"], rgb,
                      name="b.hdr")
    assert np.all(plain[:, -1] == 0)
    assert np.all(wrapped[:, -1] > 0)
    assert np.all(plain[:, 0] > 0)


@pytest.mark.parametrize("extra", [[], ["-compat"], ["-compat", "-1"]])
def test_pipe_input(tmp_path, rad_env, extra):
    """Input from a pipe gives the same bytes as input from a (seekable) file."""
    src = tmp_path / "in.hdr"
    write_hdr(src, picture(17, 26, seed=4), rad_env)
    args = [*extra, "-x", "/2", "-y", "/2", "-r", ".6"]
    exe = tool("gaussfilt")
    from_file = run(["sh", "-c", f'"{exe}" {" ".join(args)} < "{src}"'], env=rad_env).stdout
    from_pipe = run(["sh", "-c", f'cat "{src}" | "{exe}" {" ".join(args)}'], env=rad_env).stdout
    assert from_pipe == from_file and len(from_file) > 100


def test_header_records_command_line(tmp_path, rad_env):
    out, _ = filt(tmp_path, rad_env, ["-x", "/2", "-r", ".6", "-stack", "1"],
                  picture(6, 8), ["SOFTWARE=test-provenance"])
    lines = header_lines(out)
    assert "SOFTWARE=test-provenance" in lines
    assert any(line.endswith("gaussfilt -x /2 -r .6 -stack 1 " + str(tmp_path / "in.hdr"))
               for line in lines)


# ------------------------------------------------------------ errors

@pytest.mark.parametrize("args,needle", [
    (["-x", "0"], "-x: 0 is out of range"),
    (["-x", "/0"], "'/0'"),
    (["-x", "/-2"], "'/-2'"),
    (["-x", "abc"], "'abc'"),
    (["-y", "-5"], "-y: -5 is out of range"),
    (["-r", "0"], "'0'"),
    (["-r", "-1"], "'-1'"),
    (["-r", "1x"], "'1x'"),
    (["-e", "0"], "'0'"),
    (["-stack", "0"], "-stack: 0 is out of range"),
    (["-stack", "5"], "-stack 5"),
    (["-stack", "2", "-y", "5"], "-y 5"),
    (["-x", "/100"], "0 x"),
    (["-compat", "-wrap"], "-wrap"),
    (["-compat", "-stack", "2"], "-stack"),
    (["-compat", "-x", "/0.5", "-r", ".6"], "enlarging"),
    (["-compat", "-x", "/2", "-r", ".1"], "narrow"),
    (["-q"], "'-q'"),
    (["-t", "2"], "unknown option '-t'"),
])
def test_bad_arguments(tmp_path, rad_env, args, needle):
    src = tmp_path / "in.hdr"
    write_hdr(src, picture(12, 18), rad_env)
    p = gf(args, rad_env, src, check=False)
    err = p.stderr.decode()
    assert p.returncode != 0 and p.stdout == b""
    assert err.startswith("gaussfilt: ") and needle in err, err


def test_bad_inputs(tmp_path, rad_env):
    good = tmp_path / "in.hdr"
    write_hdr(good, picture(12, 18), rad_env)
    data = good.read_bytes()
    cases = {
        "notpic.hdr": (b"P6\n3 3\n255\n" + b"\0" * 27, "not a Radiance picture"),
        "empty.hdr": (b"", "empty"),
        "badres.hdr": (re.sub(rb"-Y +12 \+X +18", b"-Y 12 +X zz", data), "resolution"),
        "zero.hdr": (re.sub(rb"-Y +12 \+X +18", b"-Y 0 +X 18", data), "out of range"),
        "nofmt.hdr": (data.replace(b"FORMAT=32-bit_rle_rgbe\n", b""), "FORMAT"),
    }
    assert re.search(rb"-Y +12 \+X +18", data)
    for name, (content, needle) in cases.items():
        path = tmp_path / name
        path.write_bytes(content)
        p = gf(["-x", "/2", "-r", ".6"], rad_env, path, check=False)
        assert p.returncode != 0 and p.stdout == b"", name
        assert p.stderr.decode().startswith("gaussfilt: ") and needle in p.stderr.decode(), name
    p = gf([], rad_env, tmp_path / "missing.hdr", check=False)
    assert p.returncode != 0 and "missing.hdr" in p.stderr.decode()
    p = gf([str(good)], rad_env, good, check=False)
    assert p.returncode != 0 and "more than one input" in p.stderr.decode()
    p = run([tool("gaussfilt"), "-x", "/2", "-r"], env=rad_env, input=data, check=False)
    assert p.returncode != 0 and p.stdout == b"" and "-r: missing value" in p.stderr.decode()


@pytest.mark.parametrize("extra", [[], ["-compat", "-1"], ["-compat"]])
def test_truncated_input_never_looks_complete(tmp_path, rad_env, extra):
    """A truncated input: exit ≠ 0 and the last output row is never written (the two-pass
    mode fails before its header); pvalue refuses what came out."""
    good = tmp_path / "in.hdr"
    write_hdr(good, picture(40, 30, seed=8), rad_env)
    data = good.read_bytes()
    cut = tmp_path / "cut.hdr"
    cut.write_bytes(data[: len(data) - 300])
    p = gf([*extra, "-x", "/2", "-y", "/2", "-r", ".6"], rad_env, cut, check=False)
    assert p.returncode != 0
    assert "unexpected end of file" in p.stderr.decode()
    if extra == ["-compat"]:
        assert p.stdout == b""
    out = tmp_path / "out.hdr"
    out.write_bytes(p.stdout)
    if p.stdout:
        q = run(["pvalue", "-h", "-H", "-o", "-df", str(out)], env=rad_env, check=False)
        assert q.returncode != 0 or len(q.stdout) < 20 * 15 * 3 * 4


def test_two_pass_black_picture(tmp_path, rad_env):
    src = tmp_path / "black.hdr"
    write_hdr(src, np.zeros((6, 8, 3)), rad_env)
    p = gf(["-compat", "-x", "/2"], rad_env, src, check=False)
    assert p.returncode != 0 and p.stdout == b"" and "too dark" in p.stderr.decode()
    # one pass, or the default mode, is fine with black
    assert np.all(read_hdr_bytes(tmp_path, gf(["-compat", "-1", "-x", "/2"], rad_env, src).stdout,
                                 rad_env) == 0)


def read_hdr_bytes(tmp_path: Path, data: bytes, env) -> np.ndarray:
    path = tmp_path / "bytes.hdr"
    path.write_bytes(data)
    return read_hdr(path, env)


# ------------------------------------------------------------ never crash

@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(h=st.integers(1, 40), w=st.integers(1, 40),
       fx=st.one_of(st.floats(0.3, 6).map(lambda f: f"/{f:.3g}"), st.integers(1, 50).map(str)),
       fy=st.one_of(st.floats(0.3, 6).map(lambda f: f"/{f:.3g}"), st.integers(1, 50).map(str)),
       rad=st.one_of(st.none(), st.floats(0.05, 8).map(lambda r: f"{r:.3g}")),
       wrap=st.booleans(), stack=st.sampled_from([1, 2, 3]), seed=st.integers(0, 10**6))
def test_random_never_crash(tmp_path, rad_env, h, w, fx, fy, rad, wrap, stack, seed):
    rng = np.random.default_rng(seed)
    rgb = rng.random((h, w, 3)) ** 3 * 10 ** rng.uniform(-3, 4)
    src = tmp_path / "in.hdr"
    write_hdr(src, rgb, rad_env)
    args = ["-x", fx, "-y", fy] + (["-r", rad] if rad else []) + (["-wrap"] if wrap else [])
    args += ["-stack", str(stack)]
    p = gf(args, rad_env, src, check=False)
    err = p.stderr.decode()
    if p.returncode != 0:  # only the documented refusals, each with one clean message
        assert p.returncode == 1 and p.stdout == b"", err
        assert err.startswith("gaussfilt: ") and err.count("\n") == 1, err
        assert ("does not divide" in err or "need at least 1" in err or
                "not divisible" in err), err
        return
    out = tmp_path / "out.hdr"
    out.write_bytes(p.stdout)
    got = read_hdr(out, rad_env)
    assert np.all(np.isfinite(got)) and np.all(got >= 0)
    assert got.shape[0] % stack == 0
    assert got.max() <= read_hdr(src, rad_env).max() * (1 + 1 / 128)  # a weighted mean


# ------------------------------------------------------------ memory

MEM_BOUND_MIB = 32


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")
def test_memory_20000x10000_from_pipe(tmp_path, rad_env):
    """A 20000 × 10000 over-under picture through a pipe, the workflow's options, with the
    optimised build: peak resident memory stays under 32 MiB (the picture itself is
    800 MB as floats). The input is one constant RLE row (written by pvalue) repeated."""
    import threading
    import time
    if not PLAIN.exists():
        pytest.skip("build/bin/gaussfilt missing (make -C tools)")
    w, h = 20000, 10000
    row_src = tmp_path / "row.hdr"
    write_hdr(row_src, np.full((1, w, 3), [0.3, 0.2, 0.1]), rad_env)
    data = row_src.read_bytes()
    start = data.index(b"\n\n") + 2
    start = data.index(b"\n", start) + 1
    row = data[start:]
    assert row[:2] == b"\x02\x02"  # RLE, so the stream is small
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n".encode()
    p = subprocess.Popen([str(PLAIN), "-stack", "2", "-wrap", "-x", "/3", "-y", "/3", "-r",
                          ".6"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, env=rad_env)
    out = bytearray()

    def feed():
        p.stdin.write(header)
        for _ in range(h // 100):
            p.stdin.write(row * 100)
        p.stdin.close()

    threads = [threading.Thread(target=feed),
               threading.Thread(target=lambda: out.extend(p.stdout.read()))]
    for t in threads:
        t.start()
    peak = 0.0
    while p.poll() is None:  # VmHWM only grows: the last reading is the peak so far
        rss = peak_rss_mib(p.pid)
        peak = max(peak, rss or 0.0)
        time.sleep(0.01)
    for t in threads:
        t.join()
    assert p.returncode == 0, p.stderr.read().decode()
    assert 0 < peak < MEM_BOUND_MIB, f"peak RSS {peak:.1f} MiB"
    result = tmp_path / "out.hdr"
    result.write_bytes(bytes(out))
    assert resolution(result) == (3334, 6667)


@pytest.mark.parametrize("opts", [["-x", "/2", "-y", "/2", "-r", ".55"],
                                  ["-x", "/3", "-y", "/3", "-r", ".6"]])
def test_compat_equals_pfilt_larger(tmp_path, rad_both, opts):
    """A 640×480 two-pass case. Rounding is rare at this size but does show: scaling the
    pixels by the exposure in double instead of pfilt's float changed 2 values of the /2
    case and 1 of the /3 case when this test was written."""
    src = tmp_path / "in.hdr"
    write_hdr(src, picture(480, 640, seed=21, hot=True), rad_both)
    ours, theirs = compat_and_pfilt(tmp_path, src, opts, rad_both)
    assert values(ours, "EXPOSURE") == values(theirs, "EXPOSURE")


# ------------------------------------------------------------ command-line convention

@pytest.mark.parametrize("args,named", [
    (["-h"], "star patterns"),        # pfilt's -h, not help
    (["-q"], "-q"),
    (["-x", "/0"], "-x"),
    (["-compat", "-wrap"], "-wrap"),
    (["a.hdr", "b.hdr"], "more than one input"),
])
def test_usage_error_exits_2(rad_env, args, named):
    p = gf(args, rad_env, check=False)
    err = p.stderr.decode()
    assert p.returncode == 2 and p.stdout == b"", err
    first, rest = err.split("\n", 1)
    assert first.startswith("gaussfilt: ") and named in first, err
    assert rest.startswith("usage: gaussfilt "), err


# ------------------------------------------------ overflowing sums and exact means on hard pictures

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


def gaussfilt(pic: Path, args: list[str], env, tmp: Path, name: str = "o.hdr") -> Path:
    out = tmp / name
    out.write_bytes(run([tool("gaussfilt"), *args, str(pic)], env=env).stdout)
    return out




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
