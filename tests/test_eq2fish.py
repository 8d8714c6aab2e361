"""eq2fish (tools/cmd/eq2fish.c, tools/rays/fisheye.h): an over-under stereo panorama
resampled into a 180-degree angular fisheye (-vta -vh 180 -vv 180), conserving luminance.

Against closed forms and Radiance's own tools: a uniform panorama stays uniform; a smooth
sky's and a small bright disc's flux Σ L·Ω (Ω of each fisheye pixel integrated here from
the angular fisheye's Jacobian) equal their integrals over the hemisphere; the disc lands
where Radiance's `vwrays` puts its direction (also through the output's own VIEW= line);
each eye is read from its own half, and `-eye mean` is their average. Bad input: one
error naming the value, nothing on stdout."""
from __future__ import annotations

import functools
import math
import re
import resource
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import PLAIN_BIN, read_hdr, run, tool, write_hdr
from pictures import decode, header
from radpano.hdrio import to_rgbe
from radpano.points import direction_cells
from radpano.testbed import rle_const_row

# the bright disc: a spherical cap of DISC_DEG angular radius at 1e6 W/sr/m², rounded to
# the RGBE value nearest above it that stores exactly ((244 + ½)·2^12), so that the
# panorama's whole cells hold it without RGBE's rounding
L_DISC = 244.5 * 2 ** 12
DISC_DEG = 2.0


def eq2fish(args, env, **kw) -> subprocess.CompletedProcess:
    return run([tool("eq2fish"), *map(str, args)], env=env, **kw)


def unit(az_deg: float, el_deg: float) -> np.ndarray:
    a, e = math.radians(az_deg), math.radians(el_deg)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


# ------------------------------------------------------------------ the panorama

def cell_bounds(width: int, azimuth_deg: float):
    """Each eye's cells (docs/DESIGN.md §D): the rows' top and bottom altitudes and the
    columns' azimuth ranges, radians, of a width x width/2 half."""
    half = width // 2
    r = np.arange(half)
    top = ((half - r) / half - 0.5) * np.pi
    bottom = top - np.pi / half
    c = np.arange(width)
    az = 2 * np.pi * ((width - 1) / 2 - c) / width + math.radians(azimuth_deg)
    return top, bottom, az - np.pi / width, az + np.pi / width


def smooth_cells(width: int, azimuth_deg: float, v) -> np.ndarray:
    """The exact mean over each cell of L = 1 + d·v: ∫ d dΩ over the cell in closed form
    (∫cos²b db, ∫sin b cos b db, ∫cos a da, ∫sin a da), divided by its solid angle."""
    top, bottom, a1, a2 = cell_bounds(width, azimuth_deg)
    cc = ((top / 2 + np.sin(2 * top) / 4) - (bottom / 2 + np.sin(2 * bottom) / 4))[:, None]
    sc = ((np.sin(top) ** 2 - np.sin(bottom) ** 2) / 2)[:, None]
    omega = ((np.sin(top) - np.sin(bottom))[:, None] * (a2 - a1)[None, :])
    dx = cc * (np.sin(a2) - np.sin(a1))[None, :]
    dy = cc * (np.cos(a1) - np.cos(a2))[None, :]
    dz = sc * (a2 - a1)[None, :]
    return 1 + (v[0] * dx + v[1] * dy + v[2] * dz) / omega


def disc_cells(width: int, azimuth_deg: float, centre, radius_deg=DISC_DEG, k=32):
    """The fraction of each cell inside the spherical cap of radius_deg round `centre`,
    from k x k samples equal in solid angle (uniform in sin(alt) and azimuth)."""
    half = width // 2
    top, bottom, a1, a2 = cell_bounds(width, azimuth_deg)
    out = np.zeros((half, width))
    cosr = math.cos(math.radians(radius_deg))
    c = np.asarray(centre, float) / np.linalg.norm(centre)
    alt_c = math.asin(c[2])
    reach = math.radians(radius_deg) + 2 * np.pi / width * 2
    rows = np.nonzero((bottom <= alt_c + reach) & (top >= alt_c - reach))[0]
    t = (np.arange(k) + 0.5) / k
    for r in rows:
        s = np.sin(bottom[r]) + (np.sin(top[r]) - np.sin(bottom[r])) * t      # sin(alt)
        cosa = np.sqrt(1 - s ** 2)
        az = a1[:, None] + (a2 - a1)[:, None] * t[None, :]                    # (W, k)
        dots = (cosa[None, None, :] * (np.cos(az)[:, :, None] * c[0] + np.sin(az)[:, :, None] * c[1])
                + s[None, None, :] * c[2])                                    # (W, k, k)
        out[r] = (dots >= cosr).mean(axis=(1, 2))
    return out


def write_pano(path, top: np.ndarray, bottom: np.ndarray, env, extra=None):
    """An over-under picture from two grey half pictures (half x W), written by pvalue."""
    grey = np.concatenate([top, bottom])[..., None].repeat(3, axis=-1)
    write_hdr(path, grey, env, extra)
    return path


def stored_cells(path, env):
    """The panorama's values as Radiance decodes them (grey: channel 0), each half."""
    v = read_hdr(path, env)[..., 0]
    half = v.shape[0] // 2
    return v[:half], v[half:]


def cell_flux(values: np.ndarray, azimuth_deg: float) -> float:
    top, bottom, a1, a2 = cell_bounds(values.shape[1], azimuth_deg)
    omega = (np.sin(top) - np.sin(bottom))[:, None] * (a2 - a1)[None, :]
    return float((values * omega).sum())


# ------------------------------------------------------------------ the fisheye

def jacobian(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The angular fisheye's solid angle per unit image area, (π/2)²·sin θ/θ, θ = ρπ/2:
    dΩ = sin θ dθ dφ with θ = ρπ/2 and du dv = ρ dρ dφ."""
    theta = np.hypot(u, v) * np.pi / 2
    safe = np.where(theta > 0, theta, 1.0)
    return (np.pi / 2) ** 2 * np.where(theta > 0, np.sin(theta) / safe, 1.0)


def sub_grid(n: int, k: int) -> np.ndarray:
    """The image coordinate (u, or −v) of k midpoints per pixel of n, pixel by pixel."""
    t = (np.arange(k) + 0.5) / k
    return 2 * (np.arange(n)[:, None] + t[None, :]).ravel() / n - 1


@functools.lru_cache(maxsize=None)
def fisheye_omega(n: int, k: int = 4) -> np.ndarray:
    """Each fisheye pixel's solid angle, the Jacobian integrated over the whole pixel (k x k
    midpoints; it is smooth), and 0 where the pixel's centre is outside the circle (no
    view ray there for evalglare; eq2fish writes those black). Row block by row block."""
    u = sub_grid(n, k)
    om = np.zeros((n, n))
    for y0 in range(0, n, 64):
        y1 = min(n, y0 + 64)
        v = -u[y0 * k:y1 * k]
        jac = jacobian(u[None, :], v[:, None])
        om[y0:y1] = jac.reshape(y1 - y0, k, n, k).mean(axis=(1, 3)) * (2 / n) ** 2
    return np.where(inside_mask(n), om, 0.0)


def inside_mask(n: int) -> np.ndarray:
    c = (np.arange(n) + 0.5) * 2 / n - 1
    return np.hypot(c[None, :], c[:, None]) <= 1


def fish(pano, env, tmp_path, args, name="fish.hdr"):
    out = tmp_path / name
    out.write_bytes(eq2fish([*args, pano], env).stdout)
    return out


def radiance_rays(view: list[str], n: int, env, at=None) -> np.ndarray:
    """Radiance's rays of an n x n view (vwrays -ff): every pixel's, top row first, as
    (n, n, 3) directions; or, with `at` ((m, 2) pixel positions x, y-from-the-top,
    centres at integers), the directions through those points (vwrays -i)."""
    cmd = ["vwrays", "-ff", *view, "-x", str(n), "-y", str(n)]
    if at is None:
        raw = run(cmd, env=env).stdout
        return np.frombuffer(raw, np.float32).reshape(n, n, 6)[..., 3:].astype(float)
    xy = np.column_stack([at[:, 0], n - 1 - at[:, 1]])          # vwrays -i: y from the bottom
    text = "".join(f"{x:.6f} {y:.6f}\n" for x, y in xy).encode()
    raw = run(["vwrays", "-i", *cmd[1:]], env=env, input=text).stdout
    return np.frombuffer(raw, np.float32).reshape(-1, 6)[:, 3:].astype(float)


def radiance_position(view: list[str], n: int, d: np.ndarray, env) -> np.ndarray:
    """Where Radiance's view puts direction d: the nearest of its pixel rays, refined on a
    grid of 1/20 pixel round it (x, y from the top, pixel centres at integers)."""
    rays = radiance_rays(view, n, env)
    rays /= np.maximum(np.linalg.norm(rays, axis=-1, keepdims=True), 1e-30)
    y, x = np.unravel_index(np.argmax(rays @ d), (n, n))
    off = np.arange(-20, 21) / 20
    grid = np.array([(x + a, y + b) for b in off for a in off], float)
    r = radiance_rays(view, n, env, at=grid)
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    return grid[np.argmax(r @ d)]


def centroid(flux: np.ndarray) -> np.ndarray:
    """The flux-weighted centroid (x, y from the top, pixel centres at integers)."""
    n = flux.shape[0]
    y, x = np.mgrid[0:n, 0:n]
    return np.array([(flux * x).sum(), (flux * y).sum()]) / flux.sum()


def decoded(path, env) -> np.ndarray:
    return read_hdr(path, env)


def header_lines(path, env) -> list[str]:
    text = run(["getinfo", str(path)], env=env).stdout.decode()
    lines = [line.strip() for line in text.splitlines()[1:] if line.strip()]
    assert lines[0] == "#?RADIANCE", lines
    return lines[1:]


def view_options(az: float, el: float) -> list[str]:
    """The view the test asks for, in Radiance's words (the up vector +X straight up or
    down, as eq2fish's usage says)."""
    d = unit(az, el)
    d = np.where(np.abs(d) < 1e-12, 0.0, d)
    up = ["1", "0", "0"] if abs(abs(el) - 90) < 1e-6 else ["0", "0", "1"]
    return ["-vta", "-vp", "0", "0", "0", "-vd", *[f"{x:.17g}" for x in d], "-vu", *up,
            "-vh", "180", "-vv", "180"]


VIEW_RE = re.compile(r"^VIEW= -vta -vp (\S+) (\S+) (\S+) -vd (\S+) (\S+) (\S+) "
                     r"-vu (\S+) (\S+) (\S+) -vh 180 -vv 180$")


# ------------------------------------------------------------------ 1. uniform

PIXEL = bytes([200, 100, 50, 130])          # (m + ½)·2^(130 − 136), stored
STORED = (np.array([200, 100, 50]) + 0.5) / 64
EXPOSURES = ["EXPOSURE=2", "EXPOSURE=1.25"]  # product 2.5, divided out

UNIFORM = [  # (az, el, -azimuth, eye, N)
    (0, 0, 0, "left", 16), (180, 0, 0, "right", 33), (-135, 45, 100, "mean", 100),
    (37, 90, 0, "left", 64), (0, -90, -30, "right", 257), (290, -60, 359, "mean", 128),
]


@pytest.fixture(scope="module")
def uniform_pano(tmp_path_factory) -> object:
    """A 128 x 128 panorama, every pixel PIXEL, with two EXPOSURE lines, a VIEW and a
    PIXASPECT of its own (dropped) and a provenance line (kept)."""
    path = tmp_path_factory.mktemp("uniform") / "pano.hdr"
    extra = ["SOFTWARE=radpano-test", *EXPOSURES, "VIEW= -vtc -vh 360 -vv 180",
             "PIXASPECT=1"]
    path.write_bytes(header(128, 128, extra) + rle_const_row(128, PIXEL) * 128)
    return path


@pytest.mark.parametrize("az,el,A,eye,n", UNIFORM)
def test_uniform_panorama_gives_a_uniform_fisheye(tmp_path, rad_env, uniform_pano, az, el,
                                                  A, eye, n):
    out = fish(uniform_pano, rad_env, tmp_path, ["-eye", eye, "-az", az, "-el", el,
                                                 "-azimuth", A, "-res", n])
    got = decoded(out, rad_env)
    assert got.shape == (n, n, 3)
    inside = inside_mask(n)
    want = STORED / 2.5                          # true radiance: EXPOSURE divided out
    assert (np.abs(got[inside] - want) <= want / 256).all(), np.abs(got[inside] - want).max()
    assert (got[~inside] == 0).all()
    # the header: the input's provenance, no EXPOSURE, the command line, the VIEW
    lines = header_lines(out, rad_env)
    assert lines[0] == "SOFTWARE=radpano-test" and lines[-1] == "FORMAT=32-bit_rle_rgbe", lines
    assert not [ln for ln in lines if ln.startswith(("EXPOSURE", "PIXASPECT"))], lines
    assert lines[1].endswith(f"eq2fish -eye {eye} -az {az} -el {el} -azimuth {A} -res {n} "
                             f"{uniform_pano}"), lines
    views = [ln for ln in lines if ln.startswith("VIEW=")]
    assert len(views) == 1 and lines[2] == views[0], lines
    m = VIEW_RE.match(views[0])
    assert m, views[0]
    nums = np.array([float(x) for x in m.groups()])
    want_view = [float(x) for x in view_options(az, el)[2:5] + view_options(az, el)[6:9]
                 + view_options(az, el)[10:13]]
    np.testing.assert_allclose(nums, want_view, atol=1e-9)
    # Radiance reads the view and the size from the picture itself
    assert run(["vwrays", "-d", str(out)], env=rad_env).stdout.split() == \
        [b"-x", str(n).encode(), b"-y", str(n).encode()]


def test_the_view_line_exactly_and_the_viewpoint_recorded(tmp_path, rad_env, uniform_pano):
    out = fish(uniform_pano, rad_env, tmp_path, ["-vp", "1", "2.5", "-3", "-res", "16"])
    views = [ln for ln in header_lines(out, rad_env) if ln.startswith("VIEW=")]
    assert views == ["VIEW= -vta -vp 1 2.5 -3 -vd 1 0 0 -vu 0 0 1 -vh 180 -vv 180"]
    out = fish(uniform_pano, rad_env, tmp_path, ["-az", "-270", "-res", "16"])
    views = [ln for ln in header_lines(out, rad_env) if ln.startswith("VIEW=")]
    assert views == ["VIEW= -vta -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 180 -vv 180"]
    out = fish(uniform_pano, rad_env, tmp_path, ["-az", "90", "-el", "90", "-res", "32"])
    views = [ln for ln in header_lines(out, rad_env) if ln.startswith("VIEW=")]
    assert views == ["VIEW= -vta -vp 0 0 0 -vd 0 0 1 -vu 1 0 0 -vh 180 -vv 180"]
    # run-length encoded scanlines (as Radiance writes any picture 17 to 32767 wide)
    data = out.read_bytes()
    assert data.split(b"\n-Y 32 +X 32\n", 1)[1][:4] == bytes([2, 2, 0, 32])



def test_the_default_supersampling(tmp_path, rad_env):
    """-ss by default: max(3, ceil(W/N)) (W = 256: 3 for N = 200, where ceil(W/N) is 2;
    16 for N = 16)."""
    rng = np.random.default_rng(7)
    grey = rng.uniform(0.1, 2, (256, 256))
    pano = write_pano(tmp_path / "pano.hdr", grey[:128], grey[128:], rad_env)

    def body(args):
        return eq2fish([*args, "-az", 20, pano], rad_env).stdout.split(b"\n\n", 1)[1]

    for n, s in ((200, 3), (16, 16)):
        default = body(["-res", n])
        assert default == body(["-res", n, "-ss", s]), (n, s)
        assert default != body(["-res", n, "-ss", s - 1]), (n, s)


def test_an_xyze_panorama_gives_an_xyze_fisheye(tmp_path, rad_env):
    pano = tmp_path / "xyz.hdr"
    pano.write_bytes(header(64, 64, ["EXPOSURE=4"], fmt="32-bit_rle_xyze")
                     + rle_const_row(64, PIXEL) * 64)
    out = fish(pano, rad_env, tmp_path, ["-res", "32", "-el", "-45"])
    assert header_lines(out, rad_env)[-1] == "FORMAT=32-bit_rle_xyze"
    text = run([tool("rgbecat"), "-t", str(out)], env=rad_env).stdout.decode().split()
    values = np.array(text, float).reshape(32, 32, 3)
    inside = inside_mask(32)
    assert (np.abs(values[inside] - STORED / 4) <= STORED / 4 / 256).all()

def test_evalglare_reads_the_fisheye(tmp_path, rad_env, uniform_pano):
    """evalglare's vertical illuminance of a uniform fisheye is π·179·L."""
    out = fish(uniform_pano, rad_env, tmp_path, ["-az", "30", "-el", "10", "-res", "200"])
    p = run(["evalglare", "-V", str(out)], env=rad_env, check=False)  # -V exits 1 anyway
    ev = float(p.stdout.split()[-1])
    want = math.pi * 179 * float(STORED @ [0.265105820, 0.670105820, 0.064788360]) / 2.5
    assert abs(ev / want - 1) < 0.002, (ev, want)


# ------------------------------------------------------------------ 2, 3. flux and place

V_SMOOTH = np.array([0.3, -0.2, 0.5])    # the sky: L = 1 + d·V_SMOOTH
FLUX = [  # (az, el, -azimuth, the disc's direction (azimuth, altitude))
    (0, 0, 0, (20, 10)),
    (60, 30, 35, (80, 45)),               # -azimuth turned and an elevation of 30 degrees
    (180, -20, 0, (178, -30)),            # the disc across the panorama's seam
    (0, 90, 0, (100, 80)),                # straight up: the image's up is +X
]


def cap_integrals(c, d):
    """Over the cap of DISC_DEG round c: ∫dΩ, and ∫(d·D) dΩ = π sin²α (c·D)."""
    a = math.radians(DISC_DEG)
    return 2 * math.pi * (1 - math.cos(a)), math.pi * math.sin(a) ** 2 * float(c @ d)


@pytest.mark.parametrize("az,el,A,disc", FLUX, ids=[f"az{c[0]}-el{c[1]}-A{c[2]}" for c in FLUX])
def test_flux_conserved_and_the_disc_where_radiance_puts_it(tmp_path, rad_env, az, el, A,
                                                            disc):
    """A smooth sky and a 2-degree disc of 1e6 in a 1024 x 1024 panorama, each cell its
    mean radiance; the default fisheye (800 x 800). Σ L·Ω over the fisheye against the
    hemisphere's integral (the sky's alone and with the disc), the disc's own flux against
    its cap's, its flux-weighted centroid against the place vwrays's rays give its
    direction, and evalglare's vertical illuminance against the closed form."""
    w, n = 1024, 800
    c, d = unit(*disc), unit(az, el)
    sky = smooth_cells(w, A, V_SMOOTH)
    other = smooth_cells(w, A, -V_SMOOTH)                 # the right eye's: another sky
    plain = write_pano(tmp_path / "sky.hdr", sky, other, rad_env)
    bright = write_pano(tmp_path / "disc.hdr", sky + L_DISC * disc_cells(w, A, c), other,
                        rad_env)
    args = ["-az", az, "-el", el, "-azimuth", A]
    f_sky = decoded(fish(plain, rad_env, tmp_path, args, "sky_fish.hdr"), rad_env)[..., 0]
    out = fish(bright, rad_env, tmp_path, args, "disc_fish.hdr")
    f_all = decoded(out, rad_env)[..., 0]
    om = fisheye_omega(n)
    sky_flux = 2 * math.pi + math.pi * float(V_SMOOTH @ d)   # ∫(1 + d·V) over the hemisphere
    cap_omega, cap_cos = cap_integrals(c, d)
    disc_flux = L_DISC * cap_omega
    got_sky, got_all = float((f_sky * om).sum()), float((f_all * om).sum())
    disc_part = (f_all - f_sky) * om
    got_disc = float(disc_part.sum())
    own_disc = cell_flux(stored_cells(bright, rad_env)[0] - stored_cells(plain, rad_env)[0], A)
    where = radiance_position(view_options(az, el), n, c, rad_env)
    off = float(np.hypot(*(centroid(disc_part) - where)))
    ev = float(run(["evalglare", "-V", str(out)], env=rad_env, check=False).stdout.split()[-1])
    want_ev = 179 * (math.pi + 2 * math.pi / 3 * float(V_SMOOTH @ d) + L_DISC * cap_cos)
    print(f"\neq2fish flux az {az} el {el} A {A}: sky {got_sky / sky_flux - 1:+.4%}, all "
          f"{got_all / (sky_flux + disc_flux) - 1:+.4%}, disc {got_disc / disc_flux - 1:+.4%} "
          f"(the panorama's own {own_disc / disc_flux - 1:+.4%}), "
          f"centroid {off:.3f} px from vwrays' {where}, evalglare E_v {ev / want_ev - 1:+.4%}")
    assert abs(got_sky / sky_flux - 1) < 0.005
    assert abs(got_all / (sky_flux + disc_flux) - 1) < 0.005
    assert abs(got_disc / disc_flux - 1) < 0.01 and abs(got_disc / own_disc - 1) < 0.01
    assert off < 0.5
    assert abs(ev / want_ev - 1) < 0.01


# ------------------------------------------------------------------ 3, 4. the eyes

EYE_VIEW = (10, 5, -20)                   # az, el, -azimuth
EYES = {"left": (np.array([0.6, 0.0, 0.2]), (40, 20)),     # each eye's sky and disc
        "right": (np.array([-0.6, 0.0, -0.2]), (-30, -15))}


@pytest.fixture(scope="module")
def eye_fisheyes(tmp_path_factory, rad_env):
    """A panorama with another sky and another disc in each half, and its fisheye for each
    -eye (400 x 400)."""
    tmp = tmp_path_factory.mktemp("eyes")
    w, (az, el, A) = 1024, EYE_VIEW
    halves = [smooth_cells(w, A, v) + L_DISC * disc_cells(w, A, unit(*disc))
              for v, disc in EYES.values()]
    pano = write_pano(tmp / "pano.hdr", *halves, rad_env)
    args = ["-az", az, "-el", el, "-azimuth", A, "-res", 400]
    return {eye: decoded(fish(pano, rad_env, tmp, ["-eye", eye, *args], f"{eye}.hdr"),
                         rad_env)[..., 0] for eye in ("left", "right", "mean")}


def disc_fluxes(f: np.ndarray, env) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """Each eye's disc in fisheye f: the flux of the pixels above 10 (the sky is below 2)
    within 12 pixels of where Radiance's view puts its direction, their centroid, and
    that place."""
    az, el, _ = EYE_VIEW
    om = fisheye_omega(f.shape[0])
    out = {}
    for eye, (_, disc) in EYES.items():
        where = radiance_position(view_options(az, el), f.shape[0], unit(*disc), env)
        x0, y0 = np.round(where).astype(int)
        win = np.zeros(f.shape, bool)
        win[y0 - 12:y0 + 13, x0 - 12:x0 + 13] = True
        flux = np.where(win & (f > 10), f * om, 0.0)
        out[eye] = (float(flux.sum()), centroid(flux) if flux.sum() > 0 else None, where)
    return out


@pytest.mark.parametrize("eye", ["left", "right"])
def test_each_eye_is_read_from_its_own_half(rad_env, eye_fisheyes, eye):
    f = eye_fisheyes[eye]
    other = "right" if eye == "left" else "left"
    found = disc_fluxes(f, rad_env)
    cap = L_DISC * cap_integrals(unit(0, 0), unit(0, 0))[0]
    flux, where_c, where = found[eye]
    print(f"\neq2fish -eye {eye}: disc {flux / cap - 1:+.4%}, centroid "
          f"{np.hypot(*(where_c - where)):.3f} px from vwrays'")
    assert abs(flux / cap - 1) < 0.01, (eye, flux / cap)
    assert np.hypot(*(where_c - where)) < 0.5
    assert found[other][0] == 0.0, f"the {other} eye's disc in the {eye} eye's fisheye"
    # the sky is this eye's: Σ L·Ω less the disc is ∫(1 + d·V) over the hemisphere
    az, el, _ = EYE_VIEW
    sky = float((f * fisheye_omega(f.shape[0])).sum()) - flux
    want = 2 * math.pi + math.pi * float(EYES[eye][0] @ unit(az, el))
    assert abs(sky / want - 1) < 0.005, (sky, want)


def test_mean_is_the_average_of_the_eyes(rad_env, eye_fisheyes):
    left, right, mean = eye_fisheyes["left"], eye_fisheyes["right"], eye_fisheyes["mean"]
    avg = (left + right) / 2
    # the same sum before rounding: the three pictures' RGBE roundings apart at most
    assert (np.abs(mean - avg) <= np.maximum(mean, avg) * 2 / 256).all()
    assert (mean > 0).sum() == (avg > 0).sum() and np.abs(mean - avg).max() > 0
    found = disc_fluxes(mean, rad_env)
    cap = L_DISC * cap_integrals(unit(0, 0), unit(0, 0))[0]
    for eye in EYES:                                   # each disc at half its flux
        assert abs(found[eye][0] / (cap / 2) - 1) < 0.01, (eye, found[eye][0] / cap)


# ------------------------------------------------------------------ each pixel's mean

def view_basis(az: float, el: float):
    """D, R = normalize(D × up), U = R × D (up +Z, or +X straight up or down)."""
    d = unit(az, el)
    up = np.array([1.0, 0, 0]) if abs(abs(el) - 90) < 1e-6 else np.array([0, 0, 1.0])
    if abs(abs(el) - 90) < 1e-6:
        d = np.array([0, 0, math.copysign(1.0, el)])
    r = np.cross(d, up)
    r /= np.linalg.norm(r)
    return d, r, np.cross(r, d)


def gather(half_values: np.ndarray, azimuth_deg: float, az: float, el: float, u, v):
    """The panorama cells' values at fisheye points (u, v) (arrays), each point's
    direction by the angular fisheye's formula and its cell by radpano.points'
    direction_cells (nearest: the cell it falls in)."""
    d, r, up = view_basis(az, el)
    rho = np.hypot(u, v)
    theta = rho * np.pi / 2
    sr = np.where(rho > 0, np.sin(theta) / np.where(rho > 0, rho, 1), 0.0)
    dirs = (np.cos(theta)[..., None] * d + (sr * u)[..., None] * r + (sr * v)[..., None] * up)
    half, w = half_values.shape
    rc = direction_cells(dirs.reshape(-1, 3), w, half, azimuth_deg)
    row = np.clip(np.floor(rc[:, 0] + 0.5).astype(int), 0, half - 1)
    col = np.floor(rc[:, 1] + 0.5).astype(int) % w
    return half_values[row, col].reshape(u.shape)


def test_each_pixel_is_the_mean_over_its_own_solid_angle(tmp_path, rad_env):
    """A coarse fisheye (16 x 16, -ss 64) of a sky that steps from 1 to 0.1 at 80 degrees
    from the view direction and to 5 at 93 degrees (behind the fisheye, but within reach
    of its rim pixels' subsamples beyond the circle). Each pixel is the mean over its own
    solid angle: the panorama's cells at the pixel's 64 x 64 subsample centres, weighted
    by the Jacobian sin θ/θ, those beyond the circle left out, here (within RGBE's
    rounding) — which is the sky's mean over the pixel's solid angle to the panorama's
    resolution, and differs from the unweighted mean by up to 3 % at the rim."""
    w, n, k, (az, el, A) = 1024, 16, 64, (25, 15, 40)
    d = unit(az, el)
    sky = (0.1 + 0.9 * disc_cells(w, A, d, 80, k=4)
           + 4.9 * (1 - disc_cells(w, A, d, 93, k=4)))
    pano = write_pano(tmp_path / "pano.hdr", sky, sky, rad_env)
    got = decoded(fish(pano, rad_env, tmp_path, ["-az", az, "-el", el, "-azimuth", A,
                                                 "-res", n, "-ss", k]), rad_env)[..., 0]
    u = sub_grid(n, k)                      # the subsamples' centres, pixel by pixel
    uu, vv = np.meshgrid(u, -u)
    inside = np.hypot(uu, vv) <= 1
    jac = jacobian(uu, vv) * inside
    stored = stored_cells(pano, rad_env)[0]

    def mean(values, weight):
        def block(a):
            return a.reshape(n, k, n, k).sum(axis=(1, 3))
        return block(values * weight) / np.maximum(block(weight), 1e-300)

    want = mean(gather(stored, A, az, el, uu, vv), jac)
    mask = inside_mask(n)
    assert (np.abs(got - want) <= want / 256 + 1e-9)[mask].all(), np.abs(got - want).max()
    assert (got[~mask] == 0).all()
    # that is the mean of the sky itself over the pixel's solid angle, to the panorama's
    # resolution, and the Jacobian's weighting shows beyond RGBE's rounding
    theta = np.hypot(uu, vv) * np.pi / 2
    hi, lo = decode(to_rgbe(np.array([[1.0] * 3, [0.1] * 3], np.float32)))[:, 0]  # as stored
    exact = mean(np.where(theta <= math.radians(80), hi, lo), jac)
    assert (np.abs(want - exact)[mask] < 0.002).all(), np.abs(want - exact)[mask].max()
    flat = mean(gather(stored, A, az, el, uu, vv), inside * 1.0)
    assert ((np.abs(flat - want) > want / 256 + 0.004)[mask]).sum() >= 8


# ------------------------------------------------------------------ 5. bad input

def picture_bytes(w: int, h: int, rows: int | None = None, res: str | None = None) -> bytes:
    return header(w, h, res=res) + rle_const_row(w, PIXEL) * (h if rows is None else rows)


BAD_OPTIONS = [  # (arguments, PANO the picture; the first line's text)
    (["-foo", "PANO"], "eq2fish: unknown option '-foo'"),
    (["-res"], "eq2fish: -res: missing value"),
    (["-vp", "1", "2"], "eq2fish: -vp Z: missing value"),
    (["-az", "abc", "PANO"], "eq2fish: -az: expected a number, got 'abc'"),
    (["-azimuth", "nan", "PANO"], "eq2fish: -azimuth: expected a number, got 'nan'"),
    (["-az", "400", "PANO"], "eq2fish: -az: '400' is out of range (-360 <= AZ <= 360)"),
    (["-res", "15", "PANO"], "eq2fish: -res: 15 is out of range (16..8192)"),
    (["-res", "8193", "PANO"], "eq2fish: -res: 8193 is out of range (16..8192)"),
    (["-res", "1.5", "PANO"], "eq2fish: -res: expected an integer, got '1.5'"),
    (["-ss", "0", "PANO"], "eq2fish: -ss: 0 is out of range (1..64)"),
    (["-ss", "65", "PANO"], "eq2fish: -ss: 65 is out of range (1..64)"),
    (["-el", "91", "PANO"], "eq2fish: -el: '91' is out of range (-90 <= EL <= 90)"),
    (["-el", "-90.5", "PANO"], "eq2fish: -el: '-90.5' is out of range (-90 <= EL <= 90)"),
    (["-eye", "both", "PANO"], "eq2fish: -eye: expected one of left/right/mean, got 'both'"),
    (["PANO", "PANO"], "eq2fish: more than one input file"),
]


@pytest.mark.parametrize("args,first", BAD_OPTIONS, ids=[" ".join(a) for a, _ in BAD_OPTIONS])
def test_a_usage_error_names_the_bad_value(tmp_path, rad_env, args, first):
    pano = tmp_path / "pano.hdr"
    pano.write_bytes(picture_bytes(32, 32))
    p = eq2fish([str(pano) if a == "PANO" else a for a in args], rad_env, check=False)
    err = p.stderr.decode()
    assert p.returncode == 2 and p.stdout == b"", err
    assert err.splitlines()[0].startswith(first), err
    assert "usage: eq2fish" in err


BAD_PICTURES = {  # the bytes, the message after "eq2fish: FILE: "
    "odd height": (picture_bytes(33, 33), "size 33 x 33: the height is odd"),
    "not square": (picture_bytes(64, 32), "size 64 x 32 is not an over-under stereo panorama"),
    "tall": (picture_bytes(32, 64), "size 32 x 64 is not an over-under stereo panorama"),
    "orientation": (picture_bytes(32, 32, res="+Y 32 +X 32"), "orientation is not '-Y H +X W'"),
    "truncated": (picture_bytes(32, 32, rows=20), "scanline 20: unexpected end of file"),
    "right eye's half truncated": (picture_bytes(32, 32, rows=31),
                                   "scanline 31: unexpected end of file"),
    # 2^17 square, the reader's largest: each eye 100 GB as floats, never allocated
    "claims 2^17 square": (header(1 << 17, 1 << 17), "scanline 0: unexpected end of file"),
    "not a picture": (b"P6\n2 2\n255\n" + bytes(12), "not a Radiance picture"),
    "empty": (b"", "empty file, not a Radiance picture"),
    "bad format": (header(32, 32, fmt="32-bit_rle_rgbf") + rle_const_row(32, PIXEL) * 32,
                   "unsupported FORMAT '32-bit_rle_rgbf'"),
}


@pytest.mark.parametrize("case", sorted(BAD_PICTURES))
@pytest.mark.parametrize("eye", ["left", "mean"])
def test_a_bad_panorama_is_one_error_and_no_output(tmp_path, rad_env, case, eye):
    data, needle = BAD_PICTURES[case]
    pano = tmp_path / "bad.hdr"
    pano.write_bytes(data)
    p = eq2fish(["-eye", eye, "-res", 16, pano], rad_env, check=False)
    err = p.stderr.decode()
    assert p.returncode == 1 and p.stdout == b"", err
    assert err.count("\n") == 1 and err.startswith(f"eq2fish: {pano}: ") and needle in err, err


def test_a_missing_file_and_a_full_disk_are_one_error(tmp_path, rad_env):
    miss = tmp_path / "nosuch.hdr"
    p = eq2fish([miss], rad_env, check=False)
    err = p.stderr.decode()
    assert p.returncode == 1 and p.stdout == b"" and err.count("\n") == 1, err
    assert err.startswith(f"eq2fish: cannot open '{miss}': No such file"), err
    pano = tmp_path / "pano.hdr"
    pano.write_bytes(picture_bytes(32, 32))
    with open("/dev/full", "wb") as full:
        p = subprocess.run([tool("eq2fish"), "-res", "64", str(pano)], env=rad_env,
                           stdout=full, stderr=subprocess.PIPE)
    err = p.stderr.decode()
    assert p.returncode == 1 and err.count("\n") == 1 and "write error" in err, err


def test_stdin_is_the_missing_or_dash_input(tmp_path, rad_env):
    pano = tmp_path / "pano.hdr"
    pano.write_bytes(picture_bytes(32, 32))
    named = eq2fish(["-res", 20, pano], rad_env).stdout
    dash = eq2fish(["-res", 20, "-"], rad_env, input=pano.read_bytes()).stdout
    none = eq2fish(["-res", 20], rad_env, input=pano.read_bytes()).stdout
    body = named.split(b"\n\n", 1)[1]
    assert dash.split(b"\n\n", 1)[1] == body and none.split(b"\n\n", 1)[1] == body


def test_holds_one_eye_only(tmp_path, rad_env):
    """A 4096 x 4096 panorama (each eye's half 100 MB as float RGB, the whole 200 MB)
    through the plain build under a 170 MB address-space limit, for each -eye."""
    w = 4096
    pano = tmp_path / "big.hdr"
    pano.write_bytes(picture_bytes(w, w))

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (170 << 20, 170 << 20))

    for eye in ("left", "right", "mean"):
        p = subprocess.run([str(PLAIN_BIN / "eq2fish"), "-eye", eye, "-res", "16", "-ss", "1",
                            str(pano)], capture_output=True, preexec_fn=limit, timeout=120)
        assert p.returncode == 0, (eye, p.stderr.decode())
        out = tmp_path / f"{eye}.hdr"
        out.write_bytes(p.stdout)
        got = decoded(out, rad_env)
        assert (np.abs(got[inside_mask(16)] - STORED) <= STORED / 256).all(), eye


# ------------------------------------------------------------------ 6. the property

@settings(max_examples=12, deadline=None)
@given(half=st.integers(2, 48), n=st.integers(16, 48), eye=st.sampled_from(["left", "right", "mean"]),
       az=st.floats(-360, 360, allow_subnormal=False),
       el=st.one_of(st.floats(-90, 90, allow_subnormal=False), st.sampled_from([-90.0, 90.0])),
       azimuth=st.floats(-360, 360, allow_subnormal=False), ss=st.sampled_from([None, 1, 2, 5]),
       pixel=st.tuples(st.integers(128, 255), st.integers(0, 255), st.integers(0, 255),
                       st.integers(100, 160)))
def test_a_uniform_panorama_stays_uniform_for_any_view(tmp_path_factory, rad_env, half, n,
                                                       eye, az, el, azimuth, ss, pixel):
    w = 2 * half
    pano = tmp_path_factory.mktemp("prop") / "pano.hdr"
    pano.write_bytes(header(w, w) + bytes(pixel) * (w * w) if w < 8
                     else header(w, w) + rle_const_row(w, bytes(pixel)) * w)
    args = ["-eye", eye, "-az", repr(az), "-el", repr(el), "-azimuth", repr(azimuth),
            "-res", n] + (["-ss", ss] if ss else [])
    p = eq2fish([*args, pano], rad_env)
    out = pano.with_name("fish.hdr")
    out.write_bytes(p.stdout)
    got = decoded(out, rad_env)
    want = decode(np.array(pixel, np.uint8))
    inside = inside_mask(n)
    assert (np.abs(got[inside] - want) <= want.max() / 256 + 1e-12).all()
    assert (got[~inside] == 0).all()
