"""eqrays: stereo / mono equirect rays, against cnt | rcalc and by its own properties.

-compat is compared number for number (as text) with Radiance's rcalc on the stock
view360stereo.cal, on our cal/view360stereo_jitter.cal (the paper's jitter) and on
cal/view360mono.cal. The default mode is checked by what its rays must satisfy, with
the geometry recovered from the rays themselves (docs/DESIGN.md §D).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import run, tool
from radpano.testbed import LIT_BOX_SCENE

IPD = 0.06


def eqrays(*args, env=None, check=True):
    return run([tool("eqrays"), *map(str, args)], env=env, check=check)


def rays_fd(*args, env=None) -> np.ndarray:
    """Rays as an N×6 float64 array from `eqrays -fd`."""
    out = eqrays(*args, "-fd", env=env).stdout
    return np.frombuffer(out, dtype=np.float64).reshape(-1, 6)


def rcalc(cal: str, W: int, H: int, defs: str, env) -> str:
    cmd = f'cnt {H} {W} | rcalc -f {cal} -e "XD:{W};YD:{H};{defs}"'
    return run(["sh", "-c", cmd], env=env).stdout.decode()


def angles(rays: np.ndarray):
    """Azimuth and altitude of each ray's direction."""
    d = rays[:, 3:]
    return np.arctan2(d[:, 1], d[:, 0]), np.arcsin(np.clip(d[:, 2], -1, 1))


def eye_offset(rays: np.ndarray, vp, ex=0.0, ez=0.0) -> np.ndarray:
    """EY of each ray: the origin's offset from vp along (−sin az, cos az, 0), after
    taking out the EX (forward) and EZ (up) terms, computed from the direction."""
    d = rays[:, 3:]
    az, alt = angles(rays)
    side = np.stack([-np.sin(az), np.cos(az), np.zeros_like(az)], axis=1)
    up = np.stack([-np.cos(az) * np.sin(alt), -np.sin(az) * np.sin(alt), np.cos(alt)], axis=1)
    rest = rays[:, :3] - np.asarray(vp) - ex * d - ez * up
    ey = np.sum(rest * side, axis=1)
    # nothing else may be left in the origin
    assert np.max(np.abs(rest - ey[:, None] * side)) < 1e-12
    return ey


def pixel_offsets(rays: np.ndarray, W: int, H: int, mono: bool):
    """Per ray: (jitter in columns, jitter in rows) of the sample from its pixel centre,
    recovered from the direction, with the azimuth taken modulo 360°."""
    n = len(rays)
    rows = np.arange(n) // W
    cols = np.arange(n) % W
    az, alt = angles(rays)
    band = H if mono else H // 2
    px = az * W / (2 * math.pi)
    dx = px - ((W - 1) / 2 - cols)
    dx = (dx + W / 2) % W - W / 2            # wrap around the seam
    py = (alt / math.pi + 0.5) * band       # 0 at the nadir, band at the zenith
    dy = py - (band - 0.5 - rows % band)
    return dx, dy, rows, cols


# ------------------------------------------------------------------ -compat

COMPAT_CASES = [
    # W, H, (X, Y, Z), IPD, EX, EZ
    (8, 4, ("0", "0", "0"), "0.06", "0", "0"),
    (13, 6, ("0.1", "-2.5", "1.7"), "0.065", "0.07", "0.1"),
    (24, 16, ("1e-3", "3", "-0.1"), "0.07", "-0.05", "0.12"),
    (2, 2, ("-1.25", "0.5", "2"), "0", "0.06", "-0.1"),
    (50, 10, ("2", "1.5", "1.2"), "0.063", "0.06", "0.1"),
]


def compat_args(W, H, vp, ipd, ex, ez):
    return ["-x", W, "-y", H, "-vp", *vp, "-ipd", ipd, "-ex", ex, "-ez", ez]


def compat_defs(vp, ipd, ex, ez):
    return f"X:{vp[0]};Y:{vp[1]};Z:{vp[2]};IPD:{ipd};EX:{ex};EZ:{ez}"


@pytest.mark.parametrize("W,H,vp,ipd,ex,ez", COMPAT_CASES)
def test_compat_equals_stock_view360stereo(rad_both, W, H, vp, ipd, ex, ez):
    ref = rcalc("view360stereo.cal", W, H, compat_defs(vp, ipd, ex, ez), rad_both)
    ours = eqrays(*compat_args(W, H, vp, ipd, ex, ez), "-compat", "-fa").stdout.decode()
    assert ours.count("\n") == W * H
    assert ours == ref


@pytest.mark.parametrize("W,H,vp,ipd,ex,ez", COMPAT_CASES)
def test_compat_jitter_equals_paper_cal(rad_both, W, H, vp, ipd, ex, ez):
    ref = rcalc("view360stereo_jitter.cal", W, H, compat_defs(vp, ipd, ex, ez), rad_both)
    ours = eqrays(*compat_args(W, H, vp, ipd, ex, ez), "-compat", "-j", "1.2", "-fa")
    assert ours.stdout.decode() == ref
    # and the jitter is really there: not the stock cal's rays
    assert ref != rcalc("view360stereo.cal", W, H, compat_defs(vp, ipd, ex, ez), rad_both)


def test_jitter_cal_is_the_papers_equation(rad_env, tmp_path):
    """cal/view360stereo_jitter.cal with its default J gives the rays of the paper's
    equation (1) written literally (0.6 in place of J)."""
    from conftest import ROOT
    text = (ROOT / "cal" / "view360stereo_jitter.cal").read_text()
    lines = text.splitlines()
    px = [i for i, l in enumerate(lines) if l.startswith("px =")]
    py = [i for i, l in enumerate(lines) if l.startswith("py =")]
    assert len(px) == 1 and len(py) == 1
    lines[px[0]] = "px = (XD-1)/2 - $2 + 0.6*(1-2*rand(3.5381*recno+17.385));"
    lines[py[0]] = "py = YD-.5 - $1 + 0.6*(1-2*rand(-1.568*recno+4.2874));"
    (tmp_path / "paper.cal").write_text("\n".join(lines) + "\n")
    W, H = 20, 8
    defs = "X:0.1;Y:0.2;Z:1.5;IPD:0.065;EX:0.06;EZ:0.1"
    ours = rcalc("view360stereo_jitter.cal", W, H, defs, rad_env)
    paper = rcalc(str(tmp_path / "paper.cal"), W, H, defs, rad_env)
    assert ours == paper


def test_paper_jitter_first_values(rad_env):
    """0.6(1 − 2 rand(3.5381 recno + 17.385)) for recno 1…5, as docs/DESIGN.md §D lists
    them: recovered from the azimuth of the first five rays of -compat -j 1.2."""
    W, H = 4096, 2
    rays = rays_fd("-x", W, "-y", H, "-compat", "-j", "1.2", "-rows", 0, 1)[:5]
    dx, _, _, _ = pixel_offsets(rays, W, H, mono=False)
    expect = [0.383064382, 0.196158191, -0.476657744, 0.589749653, -0.389490444]
    assert np.allclose(dx, expect, atol=1e-6)


@pytest.mark.parametrize("j,J", [("0", "0"), ("0.6", "0.3"), ("1.2", "0.6")])
@pytest.mark.parametrize("W,H,vp,ex,ez", [
    (16, 8, ("0", "0", "0"), "0", "0"),
    (30, 15, ("0.5", "-1", "1.6"), "0.06", "0.1"),
])
def test_mono_compat_equals_mono_cal(rad_both, W, H, vp, ex, ez, j, J):
    defs = f"X:{vp[0]};Y:{vp[1]};Z:{vp[2]};EX:{ex};EZ:{ez};J:{J}"
    ref = rcalc("view360mono.cal", W, H, defs, rad_both)
    ours = eqrays("-m", "-x", W, "-y", H, "-vp", *vp, "-ex", ex, "-ez", ez, "-compat",
                  "-j", j, "-fa").stdout.decode()
    assert ours == ref


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    W=st.integers(2, 40),
    h=st.integers(1, 12),
    vp=st.tuples(*[st.integers(-3000, 3000)] * 3),
    ipd=st.integers(0, 90),
    ex=st.integers(-100, 100),
    ez=st.integers(-150, 150),
    jitter=st.booleans(),
)
def test_compat_property_against_rcalc(rad_both, W, h, vp, ipd, ex, ez, jitter):
    H = 2 * h
    vps = tuple(f"{v / 1000:g}" for v in vp)
    ipds, exs, ezs = f"{ipd / 1000:g}", f"{ex / 1000:g}", f"{ez / 1000:g}"
    cal = "view360stereo_jitter.cal" if jitter else "view360stereo.cal"
    ref = rcalc(cal, W, H, compat_defs(vps, ipds, exs, ezs), rad_both)
    args = compat_args(W, H, vps, ipds, exs, ezs) + ["-compat", "-fa"]
    if jitter:
        args += ["-j", "1.2"]
    assert eqrays(*args).stdout.decode() == ref


def test_compat_keeps_the_cal_defects():
    """The stock cal traces row H/2 from the left eye, and the paper's jitter sends
    samples of each half's first row to the opposite pole: -compat keeps both."""
    W, H = 64, 8
    rays = rays_fd("-x", W, "-y", H, "-compat")
    ey = eye_offset(rays, (0, 0, 0)).reshape(H, W)
    assert np.allclose(ey[: H // 2 + 1], IPD / 2) and np.allclose(ey[H // 2 + 1:], -IPD / 2)
    jit = rays_fd("-x", W, "-y", H, "-compat", "-j", "1.2")
    _, alt = angles(jit)
    alt = alt.reshape(H, W)
    # first row of each half: near the zenith, some jittered to below −80°
    assert (alt[0] < math.radians(-80)).any() and (alt[H // 2] < math.radians(-80)).any()


# -------------------------------------------------------------- default mode

def test_unit_directions_and_eye_of_every_row():
    W, H = 32, 12
    vp, ex, ez = (0.5, -1.0, 1.6), 0.07, 0.11
    for extra in ([], ["-j", "1.2"]):
        rays = rays_fd("-x", W, "-y", H, "-vp", *vp, "-ex", ex, "-ez", ez, *extra)
        assert rays.shape == (W * H, 6)
        assert np.allclose(np.linalg.norm(rays[:, 3:], axis=1), 1, atol=1e-14)
        ey = eye_offset(rays, vp, ex, ez).reshape(H, W)
        assert np.allclose(ey[: H // 2], IPD / 2, atol=1e-14)     # left eye on top
        assert np.allclose(ey[H // 2:], -IPD / 2, atol=1e-14)     # row H/2 is right eye


def test_default_geometry_equals_cal_but_for_row_h2():
    """Unjittered, the default mode is view360stereo.cal's geometry: image centre
    towards +X, Z up, over-under; only row H/2's eye differs."""
    W, H = 20, 12
    ours = rays_fd("-x", W, "-y", H, "-vp", 1, 2, 3).reshape(H, W, 6)
    cal = rays_fd("-x", W, "-y", H, "-vp", 1, 2, 3, "-compat").reshape(H, W, 6)
    assert np.allclose(ours[..., 3:], cal[..., 3:], rtol=0, atol=1e-15)
    same = [r for r in range(H) if r != H // 2]
    assert np.allclose(ours[same], cal[same], rtol=0, atol=1e-15)
    assert not np.allclose(ours[H // 2, :, :3], cal[H // 2, :, :3], atol=1e-3)
    # centre column faces +X at the horizon-most rows, top row looks up, bottom down
    mid = ours[H // 4 - 1:H // 4 + 1, W // 2 - 1:W // 2 + 1, 3:].reshape(-1, 3)
    assert np.all(mid[:, 0] > 0.95) and np.allclose(mid.mean(axis=0)[1:], 0, atol=1e-12)
    top = math.sin(math.radians(75))   # 6 rows per eye: row centres at ±75° … ±15°
    assert np.allclose(ours[[0, H // 2], :, 5], top) and np.allclose(ours[[H // 2 - 1, H - 1], :, 5], -top)


@pytest.mark.parametrize("mono", [False, True])
def test_jitter_stays_in_pixel_band_and_side_of_pole(mono):
    W, H = 48, 16
    m = ["-m"] if mono else []
    rays = rays_fd(*m, "-x", W, "-y", H, "-j", "1.2", "-seed", 7)
    dx, dy, rows, _ = pixel_offsets(rays, W, H, mono)
    eps = 1e-9
    # within ±0.6 rows and columns of the pixel centre: never through a pole (that
    # would turn the azimuth by 180°) nor across the seam the wrong way
    assert np.all(np.abs(dx) <= 0.6 + eps)
    assert np.all(np.abs(dy) <= 0.6 + eps)
    # the first and last row of each band do get jittered (reflected at the pole)
    band = H if mono else H // 2
    edge = (rows % band == 0) | (rows % band == band - 1)
    assert np.std(dy[edge]) > 0.1
    # each sample in its own eye's band: the origin's side offset says which eye
    if not mono:
        ey = eye_offset(rays, (0, 0, 0))
        assert np.allclose(ey[rows < H // 2], IPD / 2) and np.allclose(ey[rows >= H // 2], -IPD / 2)


@pytest.mark.parametrize("P", [0.67, 1.0, 1.2])
def test_jitter_statistics_box_of_width_p(P):
    W, H = 96, 64
    rays = rays_fd("-x", W, "-y", H, "-j", P, "-seed", 3)
    dx, dy, rows, _ = pixel_offsets(rays, W, H, mono=False)
    band = H // 2
    inner = (rows % band > 0) & (rows % band < band - 1)   # no pole reflection there
    n = int(inner.sum())
    sigma = P / math.sqrt(12)
    for d in (dx[inner], dy[inner]):
        assert d.min() >= -P / 2 - 1e-9 and d.max() <= P / 2 + 1e-9
        assert d.min() < -P / 2 + 0.01 and d.max() > P / 2 - 0.01
        assert abs(d.mean()) < 4 * sigma / math.sqrt(n)
        assert abs(d.std() - sigma) < 0.05 * sigma
        hist, _ = np.histogram(d, bins=10, range=(-P / 2, P / 2))
        assert hist.min() > 0.8 * n / 10 and hist.max() < 1.2 * n / 10
    # x and y jitter are independent of each other
    assert abs(np.corrcoef(dx[inner], dy[inner])[0, 1]) < 0.06


def test_azimuth_jitter_wraps_at_seam():
    """Columns 0 and W−1 sit at the seam (−X): their samples land on both sides of it."""
    W, H = 16, 8
    rays = rays_fd("-x", W, "-y", H, "-j", 1.2, "-seed", 11)
    az, _ = angles(rays)
    cols = np.arange(len(rays)) % W
    seam = az[(cols == 0) | (cols == W - 1)]
    assert np.all(np.abs(seam) > math.pi - 2 * math.pi / W * 1.2)  # all near −X
    assert (seam > 0).any() and (seam < 0).any()


@settings(max_examples=15, deadline=None)
@given(
    W=st.integers(2, 24),
    h=st.integers(1, 10),
    cuts=st.lists(st.floats(0, 1), max_size=4),
    fmt=st.sampled_from(["-ff", "-fd", "-fa"]),
    mode=st.sampled_from([[], ["-compat"], ["-m"], ["-m", "-compat"]]),
    jitter=st.sampled_from(["0", "1.2", "0.5"]),
    seed=st.integers(0, 2**31 - 1),
)
def test_rows_tiles_concatenate_exactly(W, h, cuts, fmt, mode, jitter, seed):
    H = 2 * h
    seedarg = [] if "-compat" in mode else ["-seed", seed]
    base = ["-x", W, "-y", H, "-vp", 0.3, -1, 1.5, "-ex", 0.05, "-ez", 0.1, fmt, "-j", jitter,
            *mode, *seedarg]
    whole = eqrays(*base).stdout
    edges = sorted({0, H, *(int(c * H) for c in cuts)})
    tiles = b"".join(eqrays(*base, "-rows", a, b).stdout for a, b in zip(edges, edges[1:]))
    assert tiles == whole
    size = {"-ff": 24, "-fd": 48}.get(fmt)
    if size:
        assert len(whole) == W * H * size


def test_seed_determinism():
    args = ["-x", 32, "-y", 16, "-j", 1.2, "-fd"]
    a = eqrays(*args, "-seed", 5).stdout
    assert a == eqrays(*args, "-seed", 5).stdout
    b = eqrays(*args, "-seed", 6).stdout
    ra = np.frombuffer(a, np.float64).reshape(-1, 6)
    rb = np.frombuffer(b, np.float64).reshape(-1, 6)
    differ = np.any(ra[:, 3:] != rb[:, 3:], axis=1)
    assert differ.mean() > 0.99
    # unjittered, the seed changes nothing
    assert eqrays("-x", 8, "-y", 4, "-seed", 1).stdout == eqrays("-x", 8, "-y", 4, "-seed", 2).stdout


def test_pole_merge():
    W, H = 8, 72                          # 36 rows per eye: 5° per row
    a0, a1 = 60.0, 75.0
    rays = rays_fd("-x", W, "-y", H, "-pole", a0, a1, "-vp", 1, 2, 3)
    ey = eye_offset(rays, (1, 2, 3))
    _, alt = angles(rays)
    lat = np.degrees(np.abs(alt))
    rows = np.arange(len(rays)) // W
    sign = np.where(rows < H // 2, 1.0, -1.0)
    full = lat <= a0 + 1e-9
    gone = lat >= a1 - 1e-9
    mid = ~full & ~gone
    assert full.any() and gone.any() and mid.any()
    assert np.allclose(ey[full], sign[full] * IPD / 2, rtol=0, atol=1e-15)
    assert np.all(np.abs(ey[gone]) < 1e-15)
    f = ey[mid] * sign[mid] / (IPD / 2)
    assert np.all((f > 0) & (f < 1))
    order = np.argsort(lat[mid])
    assert np.all(np.diff(f[order]) <= 1e-12)                 # fades monotonically
    # without -pole, the eye offset is full everywhere
    plain = eye_offset(rays_fd("-x", W, "-y", H, "-vp", 1, 2, 3), (1, 2, 3))
    assert np.allclose(np.abs(plain), IPD / 2)
    # jittered: the fade follows each sample's own latitude
    jit = rays_fd("-x", W, "-y", H, "-pole", a0, a1, "-j", 1.2)
    _, jalt = angles(jit)
    jey = np.abs(eye_offset(jit, (0, 0, 0)))
    jlat = np.degrees(np.abs(jalt))
    assert np.all(jey[jlat >= a1 + 1e-9] < 1e-15)
    assert np.allclose(jey[jlat <= a0 - 1e-9], IPD / 2)


def test_mono_default():
    W, H = 30, 15
    rays = rays_fd("-m", "-x", W, "-y", H, "-vp", 1, 2, 3).reshape(H, W, 6)
    assert np.allclose(rays[..., :3], [1, 2, 3], rtol=0, atol=0)
    _, alt = angles(rays.reshape(-1, 6))
    alt = alt.reshape(H, W)
    expect = (np.arange(H - 0.5, 0, -1) / H - 0.5) * math.pi
    assert np.allclose(alt[:, 0], expect, atol=1e-12)
    assert np.all(np.diff(alt[:, 0]) < 0)            # top row looks up


def test_formats_agree():
    args = ["-x", 10, "-y", 6, "-j", 1.2, "-ex", 0.06, "-vp", 0.1, 0.2, 0.3]
    fd = np.frombuffer(eqrays(*args, "-fd").stdout, np.float64)
    ff = np.frombuffer(eqrays(*args, "-ff").stdout, np.float32)
    fa = np.array(eqrays(*args, "-fa").stdout.decode().split(), dtype=np.float64)
    assert np.array_equal(ff, fd.astype(np.float32))
    assert np.allclose(fa, fd, rtol=1e-8, atol=1e-9)
    assert np.array_equal(eqrays(*args).stdout, eqrays(*args, "-ff").stdout)  # -ff default


# --------------------------------------------------------- rtrace -iff / -fa

SCENE = LIT_BOX_SCENE


def pixels(hdr: bytes) -> bytes:
    """The scanlines of a Radiance picture: everything after the resolution line."""
    head_end = hdr.index(b"\n\n") + 2
    return hdr[hdr.index(b"\n", head_end) + 1:]


def test_rtrace_binary_and_text_rays_render_the_same(rad_env, tmp_path):
    (tmp_path / "scene.rad").write_text(SCENE)
    oct_path = tmp_path / "scene.oct"
    oct_path.write_bytes(run(["oconv", "-f", "scene.rad"], env=rad_env, cwd=tmp_path).stdout)
    W, H = 24, 12
    gen = ["-x", W, "-y", H, "-vp", 0.2, 0.1, 0.0, "-j", 1.2, "-seed", 2]
    rt = ["rtrace", "-x", str(W), "-y", str(H), "-ab", "0", "-dj", "0", "-h+"]

    def render(fmt_flag, rays):
        return run([*rt, fmt_flag, str(oct_path)], env=rad_env, input=rays).stdout

    ff = eqrays(*gen, "-ff").stdout
    fd = eqrays(*gen, "-fd").stdout
    pic_ff = render("-ffc", ff)
    pic_fd = render("-fdc", fd)
    # the same rays as text, digit for digit exact: the float32 values need 9 digits,
    # the doubles 17
    f32 = np.frombuffer(ff, np.float32).reshape(-1, 6)
    f64 = np.frombuffer(fd, np.float64).reshape(-1, 6)
    txt32 = "".join("\t".join(f"{v:.9g}" for v in r) + "\n" for r in f32.tolist()).encode()
    txt64 = "".join("\t".join(f"{v:.17g}" for v in r) + "\n" for r in f64.tolist()).encode()
    assert pixels(pic_ff) == pixels(render("-fac", txt32))
    assert pixels(pic_fd) == pixels(render("-fac", txt64))
    # eqrays' own text rays (9 digits of the doubles): the same picture but for
    # rounding in the last RGBE step
    pic_fa = render("-fac", eqrays(*gen, "-fa").stdout)
    a = np.frombuffer(pixels(pic_fa), np.uint8).reshape(H, W, 4).astype(int)
    b = np.frombuffer(pixels(pic_fd), np.uint8).reshape(H, W, 4).astype(int)
    assert (a == b).all(axis=2).mean() > 0.95
    assert np.abs(a - b).max() <= 1
    # and the picture is not trivially empty: the lamp, walls and rug all show
    assert len(np.unique(b.reshape(-1, 4), axis=0)) > 20


# ------------------------------------------------------------- bad arguments

BAD = [
    (["-x", "8", "-y", "5"], "5"),                    # odd height in stereo
    (["-x", "1", "-y", "4"], "1"),                    # W < 2
    (["-x", "8", "-y", "0", "-m"], "0"),
    (["-x", "8"], "-y"),                              # missing size
    (["-y", "8"], "-x"),
    (["-x", "2000000", "-y", "4"], "2000000"),        # absurd
    (["-x", "1000000", "-y", "1000000"], "1000000"),
    (["-x", "8x", "-y", "4"], "8x"),
    (["-x", "8", "-y", "4", "-ipd", "abc"], "abc"),
    (["-x", "8", "-y", "4", "-ipd"], "-ipd"),
    (["-x", "8", "-y", "4", "-vp", "1", "2"], "-vp"),
    (["-x", "8", "-y", "4", "-vp", "1", "nan", "3"], "nan"),
    (["-x", "8", "-y", "4", "-ex", "1e999"], "1e999"),
    (["-x", "8", "-y", "4", "-ipd", "-0.06"], "-ipd -0.06"),
    (["-x", "8", "-y", "4", "-ipd", "-0.06", "-compat"], "-ipd -0.06"),
    (["-x", "8", "-y", "4", "-vp", "1e6", "0", "0", "-ff"], "-vp 1e+06 0 0"),
    (["-x", "8", "-y", "4", "-j", "-0.5"], "-0.5"),
    (["-x", "8", "-y", "4", "-j", "3"], "3"),
    (["-x", "8", "-y", "4", "-seed", "1.5"], "1.5"),
    (["-x", "8", "-y", "4", "-rows", "0", "5"], "0 5"),
    (["-x", "8", "-y", "4", "-rows", "3", "3"], "3 3"),
    (["-x", "8", "-y", "4", "-rows", "-1", "2"], "-1"),
    (["-x", "8", "-y", "4", "-rows", "1"], "-rows"),
    (["-x", "8", "-y", "4", "-pole", "75", "60"], "75 60"),
    (["-x", "8", "-y", "4", "-pole", "60", "95"], "-pole A1: '95'"),
    (["-x", "8", "-y", "4", "-compat", "-seed", "3"], "-seed"),
    (["-x", "8", "-y", "4", "-m", "-pole", "60", "75"], "-pole"),
    (["-x", "8", "-y", "4", "-q"], "-q"),
    (["-x", "8", "-y", "4", "scene.oct"], "scene.oct"),
]


@pytest.mark.parametrize("args,named", BAD)
def test_bad_arguments(args, named):
    p = eqrays(*args, check=False)
    assert p.returncode == 2
    assert p.stdout == b""
    err = p.stderr.decode()
    first = err.splitlines()[0]
    assert first.startswith("eqrays: ")
    assert named in first
    assert sum(line.startswith("eqrays:") for line in err.splitlines()) == 1
    assert "runtime error" not in err and "AddressSanitizer" not in err


def test_usage_error_prints_the_usage():
    p = eqrays("-x", "8", check=False)
    err = p.stderr.decode().split("\n", 1)
    assert p.returncode == 2 and err[0].startswith("eqrays: ") and err[1].startswith("usage:")


# ------------------------------------------------ the smallest pictures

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
