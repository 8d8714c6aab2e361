"""Two daylight closed forms (radpano/skylight.py) and their hard-case scenes through the
workflow: a uniform sky seen through a roof opening (scenes/hard/roof_opening: the
floor's luminance rho L F, F Howell's configuration factor B-3 by superposition) and the
sun's patch below it (scenes/hard/sun_patch: rho E_n sin(alpha) / pi inside, 0 outside).

The closed forms are checked against direct integration and geometry (Hypothesis); each
scene runs `snakemake all` once (a module fixture) with the planner's own rtrace options
(no rtrace pin, the default plan base), and every stage A-F is checked against the closed
form at each reference point, both eyes, within 2 %: the closed form carried from the
point to the rays that stage's pixel traced (A its pixel centre, B its jittered ray, C-E
every subpixel ray of their render through their Gaussian, written here from the
definition; F as E), so a pixel whose footprint is not flat is still checked exactly.
For the sun, the patch's edges in the panorama are where geometry puts them, within a
pixel, in both eyes."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT
from wfutil import SNAKEMAKE

from radpano import hdrio, poles, skylight
from radpano import points as pts

ROOF = ROOT / "scenes/hard/roof_opening"
SUN = ROOT / "scenes/hard/sun_patch"
CONFIG = yaml.safe_load((ROOT / "config/config.yaml").read_text())
VIEW = CONFIG["view"]
POLE = poles.pole_range(VIEW)
SIZES = {"roof_opening": 32, "sun_patch": 64}   # the sun's patch ~12 x 8 pixels at 64
TOLERANCE = 0.02
# the sun's room as its README states it, written here apart from the scene's files, so
# that a sun moved in sun.rad moves the rendered patch away from where this puts it
SUN_ROOM = skylight.SunPatch(skylight.Rect(0, 0, 5, 5), 3.0, skylight.Rect(0.4, 0.4, 2.2, 2.2),
                             0.5, 1e9 / 179, 0.533, tuple(skylight.sun_direction(225, 50)))


# ---------------------------------------------------------------- the closed forms

side = st.floats(0.2, 4.0)
offset = st.floats(-3.0, 3.0)


@settings(max_examples=60, deadline=None)
@given(x0=offset, y0=offset, a=side, b=side, h=st.floats(0.5, 5.0), px=offset, py=offset)
def test_factor_is_the_integral_anywhere(x0, y0, a, b, h, px, py):
    """Howell B-3 by superposition against cos cos / (pi r^2) integrated over the
    opening (Gauss-Legendre): points inside and outside the footprint alike."""
    rect = skylight.Rect(x0, y0, x0 + a, y0 + b)
    want = skylight.factor_by_quadrature(px, py, rect, h, n=160)
    assert float(skylight.opening_factor(px, py, rect, h)) == pytest.approx(want, rel=1e-6,
                                                                         abs=1e-12)


def test_factor_limits_and_the_corner_case():
    """A huge opening is the whole hemisphere (F -> 1); the corner case by hand (a 1 x 1
    rectangle at height 1: 0.1385, the catalogue's value); a point straight under a
    corner sees a quarter of a centred opening twice its size."""
    big = skylight.Rect(-1e4, -1e4, 1e4, 1e4)
    assert float(skylight.opening_factor(0.3, -0.2, big, 2.0)) == pytest.approx(1, abs=1e-7)
    assert float(skylight.corner_factor(1.0, 1.0, 1.0)) == pytest.approx(0.13853, abs=1e-5)
    centred = skylight.Rect(-1, -1, 1, 1)
    assert float(skylight.opening_factor(0, 0, centred, 3.0)) == pytest.approx(
        4 * float(skylight.corner_factor(1, 1, 3.0)), rel=1e-12)


def test_sun_and_units():
    """Omega = 2 pi (1 - cos(theta/2)) (the small-angle pi (theta/2)^2 to 1e-5); the
    project's luminance 179 (0.265 R + 0.670 G + 0.065 B)."""
    th = math.radians(0.533)
    assert skylight.sun_solid_angle(0.533) == pytest.approx(math.pi * (th / 2) ** 2, rel=1e-5)
    assert skylight.luminance(1.0) == pytest.approx(179.0)
    for rgb in ([1, 0, 0], [0, 1, 0], [0, 0, 1]):
        w = float(hdrio.luminance(np.array(rgb, float))) / 179
        assert w == pytest.approx({0: 0.265, 1: 0.670, 2: 0.065}[rgb.index(1)], abs=5e-4)
    with pytest.raises(skylight.SkylightError, match="sun angle 0"):
        skylight.sun_solid_angle(0)


@settings(max_examples=40, deadline=None)
@given(az=st.floats(0, 360), alt=st.floats(15, 85), x=st.floats(0, 5), y=st.floats(0, 5))
def test_patch_is_the_opening_seen_along_the_sun(az, alt, x, y):
    """A floor point is lit iff the ray towards the sun crosses the ceiling inside the
    opening; the corners go back along s to the opening's corners."""
    s = skylight.sun_direction(az, alt)
    sun = skylight.SunPatch(skylight.Rect(-10, -10, 15, 15), 3.0, skylight.Rect(1, 1, 2.4, 1.8),
                            0.5, 1e6, 0.533, tuple(s))
    up = np.array([x, y, 0.0]) + s * 3.0 / s[2]
    assert bool(sun.lit(x, y)) == bool(sun.opening.contains(up[0], up[1]))
    back = sun.corners() + s * 3.0 / s[2]
    o = sun.opening
    np.testing.assert_allclose(back[:, :2], [[o.x0, o.y0], [o.x1, o.y0], [o.x1, o.y1],
                                             [o.x0, o.y1]], atol=1e-9)


@pytest.mark.parametrize("scene", [ROOF, SUN], ids=["roof_opening", "sun_patch"])
def test_points_csv_is_the_closed_form(scene):
    r = subprocess.run([sys.executable, str(ROOT / "bin/daylight.py"), "check", str(scene)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_the_scenes_numbers_and_a_bad_scene(tmp_path):
    roof, sun = skylight.from_scene(ROOF), skylight.from_scene(SUN)
    assert isinstance(roof, skylight.RoofOpening) and isinstance(sun, skylight.SunPatch)
    assert (roof.rho, roof.height, roof.opening) == (0.5, 3.0, skylight.Rect(1.3, 1.3, 3.7, 3.7))
    assert sun.altitude_deg == pytest.approx(50, abs=1e-6)
    assert (sun.floor, sun.height, sun.opening, sun.rho) == (
        SUN_ROOM.floor, SUN_ROOM.height, SUN_ROOM.opening, SUN_ROOM.rho)
    np.testing.assert_allclose(sun.sun_dir, SUN_ROOM.sun_dir, atol=1e-8)
    np.testing.assert_allclose(sun.corners(), SUN_ROOM.corners(), atol=1e-6)
    assert sun.patch_luminance() == pytest.approx(
        0.5 * 1e9 * skylight.sun_solid_angle(0.533) * math.sin(math.radians(50)) / math.pi,
        rel=1e-6)
    for f in ("materials.rad", "room.rad", "sky.rad", "scene.yaml"):
        (tmp_path / f).write_text((ROOF / f).read_text())
    (tmp_path / "materials.rad").write_text(
        (ROOF / "materials.rad").read_text().replace("5 0 0 0 0 0", "5 .1 .1 .1 0 0"))
    with pytest.raises(skylight.SkylightError, match="must be black plastic"):
        skylight.from_scene(tmp_path)


# ---------------------------------------------------------------- through the workflow

def run_all(tmp: Path, scene: str) -> Path:
    """`snakemake all` on the scene with the planner's own options (no rtrace pin)."""
    n = SIZES[scene]
    # glare off: the closed forms check the stages (test_suns and test_lamps check glare
    # with a sun and lamps in view)
    cfg = {"scene": f"hard/{scene}", "output": {"width": n, "height": n},
           "radiance": "pyradiance", "tiles": 2, "glare": {"enabled": False}}
    (tmp / "config.yaml").write_text(yaml.safe_dump(cfg))
    r = subprocess.run([SNAKEMAKE, "all", "-s", str(ROOT / "Snakefile"), "-d", str(tmp),
                        "--cores", "2", "--configfile", str(tmp / "config.yaml")],
                       capture_output=True, text=True)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    return tmp / "results/hard" / scene


@pytest.fixture(scope="module")
def roof_run(tmp_path_factory) -> Path:
    return run_all(tmp_path_factory.mktemp("roof_opening"), "roof_opening")


@pytest.fixture(scope="module")
def sun_run(tmp_path_factory) -> Path:
    return run_all(tmp_path_factory.mktemp("sun_patch"), "sun_patch")


def render_rays(scene_dir: Path, w: int, h: int, jitter: float, bin_dir: Path) -> np.ndarray:
    """The rays a render of w x h traced (eqrays with the run's jitter, seed and pole
    merge), (h, w, 6)."""
    vp = yaml.safe_load((scene_dir / "scene.yaml").read_text())["viewpoint"]
    cmd = [str(bin_dir / "eqrays"), "-x", str(w), "-y", str(h), "-vp", *map(str, vp),
           "-ipd", str(VIEW["ipd"]), "-ex", str(VIEW["ex"]), "-ez", str(VIEW["ez"]),
           *poles.eqrays_option(POLE).split(), "-fd"]
    if jitter:
        cmd += ["-j", str(jitter), "-seed", str(CONFIG["seed"])]
    out = subprocess.run(cmd, capture_output=True, check=True).stdout
    return np.frombuffer(out, np.float64).reshape(h, w, 6)


def gaussian_row(n_out: int, factor: int, radius: float, wrap: bool, i: int) -> np.ndarray:
    """Output pixel i's weights over factor x n_out subpixels: exp(-rho^2/R^2), rho in
    output pixels, |rho| <= 4R, wrapping at the seam or clipped at a pole, normalised."""
    rho = (np.arange(n_out * factor) + 0.5) / factor - (i + 0.5)
    if wrap:
        rho = (rho + n_out / 2) % n_out - n_out / 2
    m = np.where(np.abs(rho) <= 4 * radius, np.exp(-(rho / radius) ** 2), 0.0)
    return m / m.sum()


class Ideal:
    """The closed form as each stage's pixel sees it, along the rays it traced."""

    def __init__(self, model, scene_dir: Path, size: int, bin_dir: Path):
        self.model, self.dir, self.n, self.bin = model, scene_dir, size, bin_dir
        self.subs: dict[tuple[int, float], np.ndarray] = {}

    def sub(self, factor: int, jitter: float) -> np.ndarray:
        if (factor, jitter) not in self.subs:
            v = render_rays(self.dir, self.n * factor, self.n * factor, jitter, self.bin)
            self.subs[factor, jitter] = skylight.ray_luminance(self.model, v[..., :3],
                                                               v[..., 3:])
        return self.subs[factor, jitter]

    def pixel(self, stage: str, px: tuple[int, int]) -> float:
        if stage in "AB":
            return float(self.sub(1, 0.0 if stage == "A" else CONFIG["jitter"])[px])
        s = CONFIG["stages"]["E" if stage == "F" else stage]
        f, rad = int(s["factor"]), float(s["radius"])
        half = self.n // 2
        eye, r = divmod(px[0], half)
        sub = self.sub(f, CONFIG["jitter"])[eye * half * f:(eye + 1) * half * f]
        return float(gaussian_row(half, f, rad, False, r) @ sub
                     @ gaussian_row(self.n, f, rad, True, px[1]))


def stage_luminance(pic: Path, env) -> np.ndarray:
    return hdrio.luminance(hdrio.read_with_pvalue(pic, env), hdrio.header_info(pic, env)["exposure"])


def stage_errors(run: Path, scene_dir: Path, model, env, bin_dir) -> dict[str, dict[str, float]]:
    """stage -> "<point><eye>" -> the pixel's relative error against points.csv's value
    carried to the pixel's rays (x ideal / closed form at the point), or where the closed
    form is 0 the pixel itself in cd/m² (key suffixed "abs")."""
    sc = yaml.safe_load((scene_dir / "scene.yaml").read_text())
    points = pts.load_points(scene_dir / "points.csv")
    size = SIZES[scene_dir.name]
    ideal = Ideal(model, scene_dir, size, bin_dir)
    out: dict[str, dict[str, float]] = {}
    for stage in "ABCDEF":
        lum = stage_luminance(run / f"{stage}.hdr", env)
        assert lum.shape == (size, size), stage
        for eye in ("left", "right"):
            pix = pts.point_pixels(points, sc["viewpoint"], size, size, VIEW["ipd"],
                                   VIEW["ex"], VIEW["ez"], eye, 0.0, POLE)
            for p, px in zip(points, pix):
                at_point = float(model.floor_luminance(p.pos[0], p.pos[1]))
                want = ideal.pixel(stage, px)
                key = f"{p.name}{eye[0]}"
                if at_point == 0:
                    assert want == 0, (stage, key, "the point's pixel reaches the patch")
                    out.setdefault(stage, {})[key + "abs"] = float(lum[px])
                else:
                    out.setdefault(stage, {})[key] = float(lum[px]) / (
                        p.measured * want / at_point) - 1
    return out


def check_stages(errs: dict[str, dict[str, float]]) -> None:
    for stage, e in errs.items():
        for key, v in e.items():
            if key.endswith("abs"):
                # nothing but the patch is lit and nothing comes back from the black room:
                # exactly 0 (a Gaussian tail reaching the patch would read ~0.3 cd/m²)
                assert abs(v) <= 0.01, (stage, key, v, errs)
            else:
                assert abs(v) <= TOLERANCE, (stage, key, f"{v:+.2%}", errs)


@pytest.mark.workflow
def test_roof_opening_every_stage_meets_the_closed_form(roof_run, rad_env, bin_dir):
    """Stages A-F under the sky, each point's pixel in both eyes within 2 % of rho L F
    (measured at 32²: A-F within 1.6 %). The plan's own options: -ab 2 from the
    enclosure's reflectance, -ad 1024 -as 512 -aa .15 -ar 256 the base's, the opening
    not a window (no glass), and no -ad raised."""
    plan = json.loads((roof_run / "plan.json").read_text())
    assert plan["daylight"]["skies"] == ["source sky"] and plan["daylight"]["windows"] == []
    assert all(plan["options"][k]["source"] == "default" for k in ("aa", "ad", "as", "ar"))
    check_stages(stage_errors(roof_run, ROOF, skylight.from_scene(ROOF), rad_env, bin_dir))


@pytest.mark.workflow
def test_sun_patch_every_stage_meets_the_closed_form(sun_run, rad_env, bin_dir):
    """Stages A-F in the sun, each point's pixel in both eyes within 2 % of
    rho E_n sin(alpha) / pi inside the patch (measured at 64²: within 0.45 %, RGBE's
    step included), and the point in shadow exactly 0 in every stage."""
    errs = stage_errors(sun_run, SUN, skylight.from_scene(SUN), rad_env, bin_dir)
    assert all("Dlabs" in e and "Drabs" in e for e in errs.values())
    check_stages(errs)


@pytest.mark.workflow
@pytest.mark.parametrize("run, scene", [("roof_run", ROOF), ("sun_run", SUN)],
                         ids=["roof_opening", "sun_patch"])
def test_points_traced_meet_the_closed_form(run, scene, request):
    """The workflow's traces at the points (a 1° spot from the viewpoint): within 2 % of
    points.csv, 0.01 cd/m² where it is 0; stage V passed every stage."""
    res = request.getfixturevalue(run)
    traced = json.loads((res / "points_traced.json").read_text())
    for p in pts.load_points(scene / "points.csv"):
        if p.measured == 0:
            assert abs(traced[p.name]) <= 0.01, p.name
        else:
            assert traced[p.name] == pytest.approx(p.measured, rel=TOLERANCE), p.name
    for stage in "ABCDEF":
        assert json.loads((res / f"validation_{stage}.json").read_text())["passed"], stage


def measured_crossings(profile: np.ndarray, level: float) -> list[float]:
    """Where a pixel profile crosses `level`, linearly between pixel centres."""
    out = []
    for i in range(len(profile) - 1):
        a, b = profile[i] - level, profile[i + 1] - level
        if (a < 0) != (b < 0):
            out.append(i + a / (a - b))
    return out


def edge_errors(lum: np.ndarray, sun: skylight.SunPatch, vp, eye: str) -> list[float]:
    """|measured - geometric| crossing of the patch's edge along every row and column of
    an eye's half where the edge cuts the scan line steeply (its crossing moves at most a
    pixel to the next line, both sides), in pixels; each scan must cross as often as
    geometry says, except a corner's sliver (two crossings within 2 pixels) that pixel
    centres cannot resolve."""
    n = lum.shape[1]
    half = lum.shape[0] // 2
    band = lum[:half] if eye == "left" else lum[half:]
    level = sun.patch_luminance() / 2
    errs = []
    for axis, lines in (("row", range(half)), ("col", range(n))):
        pred = {k: skylight.scan_crossings(sun, k, axis, (n, 2 * half), vp, VIEW, eye)
                for k in lines}
        for k, cs in pred.items():
            if not cs or np.diff(cs).min(initial=np.inf) < 2:
                continue
            prof = band[k] if axis == "row" else band[:, k]
            got = measured_crossings(prof, level)
            assert len(got) == len(cs), (eye, axis, k, cs, got)
            for c, g in zip(cs, got):
                steep = all(len(pred.get(k + d, [])) == len(cs)
                            and min(abs(c - q) for q in pred[k + d]) <= 1 for d in (-1, 1))
                if steep:
                    errs.append(abs(g - c))
    return errs


def b_mismatches(lum: np.ndarray, sun: skylight.SunPatch, bin_dir: Path) -> list:
    """Stage B's pixels lit (over half the patch) where their own jittered ray does not
    land in the patch, or the other way round, leaving out rays that land within the
    penumbra (the sun's half-angle times the path to the opening, doubled)."""
    n = lum.shape[1]
    v = render_rays(SUN, n, n, CONFIG["jitter"], bin_dir)
    hit, down = skylight.floor_hits(v[..., :3], v[..., 3:])
    want = down & sun.lit(hit[..., 0], hit[..., 1])
    p = sun.patch()
    edge = np.minimum(np.minimum(np.abs(hit[..., 0] - p.x0), np.abs(hit[..., 0] - p.x1)),
                      np.minimum(np.abs(hit[..., 1] - p.y0), np.abs(hit[..., 1] - p.y1)))
    pen = 2 * sun.height / sun.sun_dir[2] * math.tan(math.radians(sun.sun_angle_deg) / 2)
    bad = (want != (lum > sun.patch_luminance() / 2)) & ~(down & (edge < pen))
    return [tuple(map(int, rc)) for rc in np.argwhere(bad)]


@pytest.mark.workflow
def test_sun_patch_edges_where_geometry_puts_them(sun_run, rad_env, bin_dir):
    """The patch's edges in the panorama, both eyes: in A and C-F the edge crosses each
    steeply cut row and column at half the patch's luminance within one pixel of where
    the pixel-centre rays' geometry puts it (measured: A within 0.49 px, C 0.33, D-F
    0.23); B (one jittered ray a pixel, so its profile is not monotonic at an edge) is lit
    exactly where its own ray lands in the patch; and the edge points' own pixels
    (skylight.edge_pixels through points.eye_pixel) each touch a lit and an unlit pixel
    of stage A. The geometry is SUN_ROOM's, the README's, not read from the scene."""
    sun = SUN_ROOM
    vp = yaml.safe_load((SUN / "scene.yaml").read_text())["viewpoint"]
    worst = {}
    for stage in "ACDEF":
        lum = stage_luminance(sun_run / f"{stage}.hdr", rad_env)
        for eye in ("left", "right"):
            errs = edge_errors(lum, sun, vp, eye)
            assert len(errs) >= 8, (stage, eye, errs)
            worst[stage + eye[0]] = round(max(errs), 3)
    assert max(worst.values()) <= 1.0, worst
    b = stage_luminance(sun_run / "B.hdr", rad_env)
    assert (b > sun.patch_luminance() / 2).sum() > 50
    assert b_mismatches(b, sun, bin_dir) == []
    a = stage_luminance(sun_run / "A.hdr", rad_env) > sun.patch_luminance() / 2
    n = a.shape[1]
    for eye in ("left", "right"):
        for edge in skylight.edge_pixels(sun, vp, (n, n), VIEW, eye):
            for r, c in edge:
                near = a[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
                assert near.any() and not near.all(), (eye, r, c)
