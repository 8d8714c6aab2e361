"""Converged interreflection (issue 14): the plan's method, the photon map artifact, and
the checks against a closed form (the integrating sphere) and between two independent
methods (photon map and deep -ab) in the office."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import ROOT, radiance_or_skip
from wfutil import SNAKEMAKE

from radpano.testbed import build_office
from radpano import hdrio, pmap, poles, sphere
from radpano import policy, plan as pl
from radpano import points as pts
from radpano.lighting import setting_options

SPHERE_DIR = ROOT / "scenes/hard/integrating_sphere"
FAST = {"dt": 0.05, "dc": 0.75, "dj": 0, "ds": 0.15, "dr": 3, "dp": 512, "st": 0.15,
        "aa": 0.2, "ar": 64, "ad": 256, "as": 128, "lr": 8, "lw": 0.005}


@pytest.fixture(scope="module")
def sph() -> sphere.Sphere:
    return sphere.from_scene(SPHERE_DIR)


@pytest.fixture(scope="module")
def sphere_oct(tmp_path_factory, rad_env) -> Path:
    d = tmp_path_factory.mktemp("sphere")
    sc = yaml.safe_load((SPHERE_DIR / "scene.yaml").read_text())
    with open(d / "sphere.oct", "wb") as f:
        subprocess.run(["oconv", "-f", *sc["files"]], cwd=SPHERE_DIR, env=rad_env, check=True,
                       stdout=f)
    return d / "sphere.oct"


def sphere_plan(rad_env, **kw) -> dict:
    sc = yaml.safe_load((SPHERE_DIR / "scene.yaml").read_text())
    return pl.build_plan(pl.PlanScene(sc["files"], SPHERE_DIR, sc["viewpoint"]),
                         pl.PlanConfig(base=FAST, user={"u": False}, target_accuracy=0.01,
                                       max_bounces=64, **kw), rad_env)


# ---------------------------------------------------------------- the closed form

def test_points_csv_is_the_closed_form():
    r = subprocess.run([sys.executable, str(ROOT / "bin/sphere.py"), "check",
                        str(SPHERE_DIR)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_closed_form_balances_the_flux(sph):
    """Energy: the wall absorbs all the flux the source emits, (1 - rho) of what reaches it,
    less what the source intercepts: integrate E over the wall numerically."""
    p = sph.radius * sphere.fibonacci_directions(40000)
    lum = sph.wall_luminance(p)                     # = 179 rho E / pi
    e = lum * math.pi / (sphere.LM_PER_W * sph.rho)
    absorbed = (1 - sph.rho) * e.mean() * 4 * math.pi * sph.radius ** 2
    f = sph.intercepted()
    reflected = sph.rho * e.mean() * 4 * math.pi * sph.radius ** 2
    # f by hand: light leaving a sphere's wall evenly fills it with one radiance L, so the
    # lamp (radius r, anywhere inside) takes 4 pi r^2 x pi L of the pi L x 4 pi R^2 that
    # leaves the wall: f = (r / R)^2, here 1.5625e-4, whatever the lamp's place
    assert f == pytest.approx((sph.lamp_radius / sph.radius) ** 2, rel=1e-6)
    # what the wall absorbs plus what the lamp swallows of the reflected light = the flux;
    # the lattice's 40000 points integrate this smooth E to ~2e-9, and the lamp's term is
    # 6e-4 of the flux, so 1e-6 holds the balance and fails without that term
    assert absorbed + f * reflected == pytest.approx(sph.flux, rel=1e-6)
    assert absorbed != pytest.approx(sph.flux, rel=1e-4)


def test_a_bad_scene_is_refused(tmp_path):
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump({"files": ["a.rad"]}))
    (tmp_path / "a.rad").write_text("void plastic c\n0\n0\n5 .5 .5 .5 .1 0\n"
                                    "c bubble s\n0\n0\n4 0 0 0 2\n")
    with pytest.raises(sphere.SphereError, match="one bubble and one light sphere"):
        sphere.from_scene(tmp_path)


# ---------------------------------------------------------------- the plan's method

def test_white_enclosure_gets_a_photon_map(rad_env):
    p = sphere_plan(rad_env)
    lt, o = p["lighting"], p["options"]
    assert lt["method"] == "photon_map" and lt["bounces_needed"] == 20   # 0.8^21 < 0.01
    assert o["ab"]["value"] == 1 and o["ap"]["value"] == "<pmap> 50"
    assert "needs 20 bounces" in o["ab"]["reason"]
    area = 4 * math.pi * 2.0 ** 2
    assert lt["photons"] == round(40000 * area)
    assert lt["gather_radius_m"] == pytest.approx(math.sqrt(50 / (math.pi * 40000)), rel=1e-4)


def test_photon_map_settings_scale_with_the_area(rad_env):
    small = sphere_plan(rad_env, photon_map={"photons_per_m2": 1000, "min_photons": 1000})
    assert small["lighting"]["photons"] == round(1000 * 4 * math.pi * 4)
    capped = sphere_plan(rad_env, photon_map={"max_photons": 200000})
    assert capped["lighting"]["photons"] == 200000
    # fewer photons than the density asks for: each estimate spans a larger radius
    assert capped["lighting"]["gather_radius_m"] > small["lighting"]["gather_radius_m"] / 3


def test_photon_map_needs_its_file(rad_env, tmp_path):
    p = sphere_plan(rad_env)
    out = tmp_path / "plan.json"
    pl.write_plan(p, out)
    with pytest.raises(ValueError, match="photon map"):
        pl.plan_options(out)
    args = pl.plan_options(out, "pmap/calibrated.gpm")
    i = args.index("-ap")
    assert args[i:i + 3] == ["-ap", "pmap/calibrated.gpm", "50"]
    assert args[args.index("-ab") + 1] == "1"


@pytest.mark.parametrize("why, kw, expect", [
    ("off", {"photon_map": {"use": "off"}}, "plan.photon_map.use: off"),
    ("cheap", {"photon_map": {"min_bounces": 30}}, "is cheap"),
])
def test_deep_ab_when_the_photon_map_is_not_wanted(rad_env, why, kw, expect):
    p = sphere_plan(rad_env, **kw)
    o, lt = p["options"], p["lighting"]
    assert lt["method"] == "ambient" and expect in lt["reason"] and "ap" not in o
    ab = o["ab"]["value"]
    assert ab == 20 and o["lr"]["value"] >= ab
    # the ab-th ambient level has weight 0.5^ab: -lw below it, or it is never traced
    assert o["lw"]["value"] <= 0.5 ** ab / 10 and o["lw"]["source"] == "scene"
    assert lt["left_out"] == pytest.approx(0.8 ** 21, rel=1e-3)


def test_a_users_ab_is_its_own_method(rad_env):
    sc = yaml.safe_load((SPHERE_DIR / "scene.yaml").read_text())
    p = pl.build_plan(pl.PlanScene(sc["files"], SPHERE_DIR, sc["viewpoint"]),
                      pl.PlanConfig(base=FAST, user={"ab": 3, "lw": 0.2}, target_accuracy=0.01,
                                    max_bounces=64), rad_env)
    assert p["lighting"]["method"] == "ambient" and "pins -ab 3" in p["lighting"]["reason"]
    assert p["lighting"]["left_out"] == pytest.approx(0.8 ** 4, rel=1e-3)
    assert "WARNING: -lw 0.2 > 0.5^3" in p["options"]["lw"]["reason"]


def test_distant_sources_get_deep_ab(rad_env, tmp_path):
    (tmp_path / "scene.rad").write_text(
        "void plastic white\n0\n0\n5 .85 .85 .85 0 0\n"
        "white bubble shell\n0\n0\n4 0 0 0 3\n"
        "void light sunlight\n0\n0\n3 1e5 1e5 1e5\nsunlight source sun\n0\n0\n4 0 0 1 0.5\n"
        "void light lamp\n0\n0\n3 100 100 100\nlamp sphere bulb\n0\n0\n4 1 0 0 .05\n")
    p = pl.build_plan(pl.PlanScene(["scene.rad"], tmp_path, (0, 0, 0)),
                      pl.PlanConfig(base=FAST, target_accuracy=0.01, max_bounces=64), rad_env)
    assert p["lighting"]["method"] == "ambient"
    assert "distant" in p["lighting"]["reason"] and "ap" not in p["options"]


# ---------------------------------------------------------------- the photon map itself

def test_photon_map_is_reproducible(sphere_oct, rad_env, tmp_path, monkeypatch):
    a, b = tmp_path / "a" / "m.gpm", tmp_path / "b" / "m.gpm"
    runs = []
    for f in (a, b):                 # relative names, as the workflow gives them
        f.parent.mkdir()
        monkeypatch.chdir(f.parent)
        runs.append(pmap.build("m.gpm", sphere_oct, 20000, rad_env))
    ra = runs[0]
    if not ra["reproducible"]:
        pytest.skip("no unprivileged PID namespace on this machine: mkpmap's photons "
                    "differ from run to run (the rule's log says so)")
    # the header names the file: the same name in two directories gives the same bytes
    assert a.read_bytes() == b.read_bytes()
    assert b"mkpmap -n 1 -apD 0.02 -apg" in a.read_bytes()[:300]


def test_photon_map_errors_name_the_problem(sphere_oct, rad_env, tmp_path):
    with pytest.raises(pmap.PmapError, match="photons 10"):
        pmap.build(tmp_path / "m.gpm", sphere_oct, 10, rad_env)
    with pytest.raises(pmap.PmapError, match="mkpmap exited"):
        pmap.build(tmp_path / "m.gpm", tmp_path / "missing.oct", 20000, rad_env)
    assert not (tmp_path / "m.gpm").exists()


# ---------------------------------------------------------------- against the closed form

def sphere_rays(sph: sphere.Sphere, n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """n directions from the centre spread over the sphere, none within 15° of the lamp."""
    d = sphere.fibonacci_directions(n)
    lamp = np.asarray(sph.lamp) / np.linalg.norm(sph.lamp)
    d = d[d @ lamp < math.cos(math.radians(15))]
    return np.zeros_like(d), d


def trace(octree: Path, o: np.ndarray, d: np.ndarray, opts: list[str], env) -> np.ndarray:
    text = "".join(f"{a[0]} {a[1]} {a[2]} {b[0]} {b[1]} {b[2]}\n" for a, b in zip(o, d))
    r = subprocess.run(["rtrace", "-h", "-ov", "-faa", *opts, str(octree)], input=text,
                       env=env, capture_output=True, text=True, check=True)
    return hdrio.luminance(np.array(r.stdout.split(), dtype=float).reshape(-1, 3))


@pytest.mark.render
@pytest.mark.parametrize("method", ["photon_map", "deep"])
def test_both_methods_meet_the_closed_form(sph, sphere_oct, rad_env, tmp_path, method):
    """The plan's photon map and its deep -ab, traced from the centre: on average within
    0.5 % of the closed form, each direction within 2 % (the final gather's sampling noise
    at this test's -ad 256; the plan's -ab 3 of old was ~38 % short)."""
    kw = ({"photon_map": {"photons_per_m2": 10000}} if method == "photon_map"
          else {"photon_map": {"use": "off"}})
    p = sphere_plan(rad_env, **kw)
    plan_json = tmp_path / "plan.json"
    pl.write_plan(p, plan_json)
    gpm = tmp_path / "s.gpm"
    if method == "photon_map":
        pmap.build(gpm, sphere_oct, p["lighting"]["photons"], rad_env)
    opts = pl.plan_options(plan_json, gpm if method == "photon_map" else None)
    o, d = sphere_rays(sph)
    got = trace(sphere_oct, o, d, opts, rad_env)
    want = sph.ray_luminance(o, d)
    rel = got / want - 1
    assert np.abs(rel).max() < 0.02, (method, rel.min(), rel.max())
    assert abs(rel.mean()) < 0.005, (method, rel.mean())


def sphere_config(tmp: Path, size: int = 32, tiles: int = 2, per_m2: int = 10000) -> Path:
    # the wheel, as wfutil.smk's runs: with make radiance's build (radiance: auto in CI)
    # the sphere's photon map is another set of photons, and at these few photons a point
    # of the closed-form checks lands 1.1 % off (their limit 1 %) and a pixel 5.2 % (5 %)
    cfg = {"scene": "hard/integrating_sphere", "output": {"width": size, "height": size},
           "radiance": "pyradiance", "tiles": tiles, "rtrace": {"u": False},
           "plan": {"base": FAST, "photon_map": {"photons_per_m2": per_m2}},
           # stage V reads a point's pixel, whose centre looks up to 5.6° away from the
           # point at 32 x 32: ~2 % off where the lamp's direct light varies (the pixels
           # themselves are checked against the closed form along their own rays)
           "validation": {"max_rmse": 3.0, "stage_spread": 0.05},
           # the lamp traced, not conserved (it is a quarter of a pixel at 32: by default
           # hidden and added afterwards, radpano/lamps.py, checked by test_lamps.py): the
           # closed-form checks follow the renders' own rays through the lamp, and C-E's
           # through their Gaussian, which is what checks the filters' width near it
           "small_lamps": {"conserve": False, "max_pixels": 1.0},
           # glare off: the sphere's checks are the stages'
           "glare": {"enabled": False}}
    path = tmp / "config.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.fixture(scope="module")
def sphere_run(tmp_path_factory) -> Path:
    wd = tmp_path_factory.mktemp("sphere_run")
    cfg = sphere_config(wd)
    r = subprocess.run([SNAKEMAKE, "all", "-s", str(ROOT / "Snakefile"), "-d", str(wd),
                        "--cores", "2", "--configfile", str(cfg)], capture_output=True,
                       text=True)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    return wd / "results/hard/integrating_sphere"


DEFAULT_POLE = poles.pole_range(yaml.safe_load((ROOT / "config/config.yaml").read_text())["view"])


def pixel_rays(w: int, h: int, ipd: float) -> tuple[np.ndarray, np.ndarray]:
    """Each pixel centre's ray of an over-under picture (view360stereo's geometry, the
    eye offset faded toward the poles as the default config's view.pole_merge asks)."""
    half = h // 2
    o = np.zeros((h, w, 3))
    d = np.zeros((h, w, 3))
    for r in range(h):
        r_in, ey = (r, ipd / 2) if r < half else (r - half, -ipd / 2)
        alt = ((half - 0.5 - r_in) / half - 0.5) * math.pi
        for c in range(w):
            az = 2 * math.pi * ((w - 1) / 2 - c) / w
            d[r, c] = [math.cos(az) * math.cos(alt), math.sin(az) * math.cos(alt),
                       math.sin(alt)]
            f = poles.fade(alt, DEFAULT_POLE)
            o[r, c] = [-ey * f * math.sin(az), ey * f * math.cos(az), 0]
    return o, d


def traced_rays(w: int, h: int, bin_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """The jittered rays a render of w x h traced: eqrays with the run's jitter and seed
    (B's at the output size; C-E's renders at their factor)."""
    r = subprocess.run([str(bin_dir / "eqrays"), "-x", str(w), "-y", str(h), "-vp", "0", "0",
                        "0", "-ipd", "0.06", "-ex", "0", "-ez", "0", "-j", "1.2", "-seed",
                        "1", *poles.eqrays_option(DEFAULT_POLE).split()],
                       capture_output=True, check=True)
    v = np.frombuffer(r.stdout, dtype=np.float32).astype(float).reshape(h, w, 6)
    return v[..., :3], v[..., 3:]


def closed_form_along(sph, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """cd/m² along rays: the wall's closed form, or the lamp's own luminance where a ray
    meets the lamp (C-E's Gaussians reach it from pixels near it)."""
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    lum = sph.ray_luminance(o, d)
    oc = o - np.asarray(sph.lamp)
    b = (oc * d).sum(-1)
    disc = b * b - ((oc * oc).sum(-1) - sph.lamp_radius ** 2)
    hit = (disc > 0) & (-b - np.sqrt(np.maximum(disc, 0)) > 0)
    lum[hit] = sphere.LM_PER_W * sph.lamp_radiance
    return lum


def gaussian_axis(n_out: int, factor: int, radius: float, wrap: bool) -> np.ndarray:
    """The stage's Gaussian as a matrix from factor x n_out subpixels to n_out pixels:
    exp(-rho^2/R^2), rho in output pixels between centres, |rho| <= 4R (wrapping at the
    seam, clipped at an eye's poles), each row normalised. Written here from the
    definition (docs/DESIGN.md), not from gaussfilt."""
    m = np.zeros((n_out, n_out * factor))
    for i in range(n_out):
        rho = (np.arange(n_out * factor) + 0.5) / factor - (i + 0.5)
        if wrap:
            rho = (rho + n_out / 2) % n_out - n_out / 2
        m[i] = np.where(np.abs(rho) <= 4 * radius, np.exp(-(rho / radius) ** 2), 0.0)
        m[i] /= m[i].sum()
    return m


def ideal_stage(sph, size: int, factor: int, radius: float, bin_dir: Path) -> np.ndarray:
    """What a filtered stage must be where the render is exact: the closed form along
    each subpixel ray its render traced, through the stage's Gaussian, each eye apart."""
    o, d = traced_rays(size * factor, size * factor, bin_dir)
    sub = closed_form_along(sph, o, d)
    half, fh = size // 2, size * factor // 2
    wy, wx = gaussian_axis(half, factor, radius, False), gaussian_axis(size, factor, radius, True)
    return np.concatenate([wy @ sub[e * fh:(e + 1) * fh] @ wx.T for e in range(2)])


@pytest.mark.workflow
def test_every_stage_meets_the_closed_form(sphere_run, sph, rad_env, bin_dir):
    """Stages A-E of the workflow on the integrating sphere against the closed form
    along the rays each traced (pixels more than 20 deg from the lamp, weighted by solid
    angle): A its pixel centres', B its jittered rays', C-E the closed form along every
    subpixel ray of their render through their Gaussian (tests/README: an independent
    Gaussian from the definition). What is left is the render's own noise (the final
    gather at -ad 256, the photon map), the same in every stage: A's per-ray error
    (measured: mean +0.13 %, RMS 0.65 %, max 4.7 %) is the yardstick.
    - A and B: RMS within 1 %, no pixel off by more than 5 %;
    - C-E: RMS no more than A's (each averages A-like rays), no pixel off by more than
      2.5 % (measured <= 1.3 %; a Gaussian 10 % too wide or 9 % too narrow puts pixels
      near the lamp 9-40 % off), and each stage's mean within 0.1 % of A's (the filters
      keep energy: a 4-sigma bound on the difference of two means over ~700 pixels whose
      rays share the lighting solution; measured 0.015-0.03 %)."""
    plan = json.loads((sphere_run / "plan.json").read_text())
    assert plan["lighting"]["method"] == "photon_map"
    assert (sphere_run / "pmap/calibrated.gpm").stat().st_size > 1000
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())["stages"]
    o, d = pixel_rays(32, 32, 0.06)
    want = {"A": closed_form_along(sph, o, d),
            "B": closed_form_along(sph, *traced_rays(32, 32, bin_dir))}
    for s in "CDE":
        want[s] = ideal_stage(sph, 32, int(cfg[s]["factor"]), float(cfg[s]["radius"]), bin_dir)
    lamp = np.asarray(sph.lamp) / np.linalg.norm(sph.lamp)
    keep = (d @ lamp) < math.cos(math.radians(20))
    w = np.cos(np.arcsin(np.clip(d[..., 2], -1, 1)))[keep]
    stats = {}
    for stage in "ABCDE":
        pic = sphere_run / f"{stage}.hdr"
        got = hdrio.luminance(hdrio.read_with_pvalue(pic, rad_env),
                              hdrio.header_info(pic, rad_env)["exposure"])
        rel = (got / want[stage] - 1)[keep]
        stats[stage] = (float((w * rel).sum() / w.sum()),
                        math.sqrt(float((w * rel ** 2).sum() / w.sum())), float(np.abs(rel).max()))
    mean_a, rms_a, _ = stats["A"]
    assert abs(mean_a) < 0.01, stats
    for stage, (mean, rms, worst) in stats.items():
        if stage in "AB":
            assert rms < 0.01 and worst < 0.05, (stage, stats)
        else:
            assert rms <= rms_a and worst < 0.025, (stage, stats)
            assert abs(mean - mean_a) < 0.001, (stage, stats)


@pytest.mark.workflow
def test_pole_rows_are_one_picture_in_both_eyes(sphere_run, rad_env):
    """The default pole merge in the workflow: stage A's rows above 75 deg (row 0 and 15
    of each eye's half at 32 x 32: 84 deg) are the same rays in both eyes, so the same
    pixels, bit for bit; the rows below 60 deg keep their eyes apart (their origins 6 cm
    apart: some pixel differs)."""
    a = hdrio.read_with_pvalue(sphere_run / "A.hdr", rad_env)
    np.testing.assert_array_equal(a[0], a[16])
    np.testing.assert_array_equal(a[15], a[31])
    assert any(not np.array_equal(a[r], a[16 + r]) for r in range(4, 12))


@pytest.mark.workflow
def test_points_traced_and_validated_against_the_closed_form(sphere_run):
    """points.csv is the closed form: the traced points within 1 %; stage V's RMSE (each
    stage's pixel at the point, 11° pixels) under 3 cd/m², checked by the run itself."""
    closed = {p.name: p.measured for p in pts.load_points(SPHERE_DIR / "points.csv")}
    traced = json.loads((sphere_run / "points_traced.json").read_text())
    for name, want in closed.items():
        assert traced[name] == pytest.approx(want, rel=0.01), name
    for stage in "ABCDE":
        v = json.loads((sphere_run / f"validation_{stage}.json").read_text())
        assert v["passed"] and v["rmse"] < 3.0 and v["rmse_traced"] < 1.0, (stage, v)


# ---------------------------------------------------------------- the office, two methods

@pytest.fixture(scope="module")
def office_oct(tmp_path_factory, rad_env) -> tuple[Path, dict]:
    d = tmp_path_factory.mktemp("office_l")
    return d, build_office(d, rad_env)


@pytest.mark.render
def test_office_photon_map_and_deep_ab_agree(office_oct, rad_env):
    """Two independent methods at the five reference points: the plan's photon map
    (the default config's: photons, bandwidth, final gather) and path tracing (-ab 40 without the
    ambient cache or a photon map, 16384 paths a point: ~0.5 % noise) agree within 1 %
    (relative RMS over the points; each point within 1.5 %)."""
    d, sc = office_oct
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())["plan"]
    p = pl.build_plan(pl.PlanScene(sc["files"], ROOT / "scenes/office", sc["viewpoint"],
                                   extra=[d / "luminaires.rad"]),
                      pl.PlanConfig.from_config(cfg, {"u": False}), rad_env)
    assert p["lighting"]["method"] == "photon_map"
    plan_json = d / "plan.json"
    pl.write_plan(p, plan_json)
    gpm = d / "office.gpm"
    pmap.build(gpm, d / "office.oct", p["lighting"]["photons"], rad_env,
               p["lighting"]["predistribution"])
    plist = pts.load_points(ROOT / "scenes/office/points.csv")
    base = pl.plan_options(plan_json, policy.PMAP_TOKEN)
    doc = json.loads(plan_json.read_text())

    def lum(spec: dict) -> np.ndarray:
        opts, _ = setting_options(base, doc, spec, str(gpm))
        got = pts.trace_luminance(d / "office.oct", sc["viewpoint"], plist, opts, rad_env,
                                  samples=1, cwd=d)
        return np.array([got[q.name] for q in plist])

    photon = lum({"method": "plan"})
    paths = lum({"method": "ambient", "ab": 40, "set": {"aa": 0, "ad": 16384, "as": 0}})
    rel = paths / photon - 1
    assert math.sqrt((rel ** 2).mean()) < 0.01 and np.abs(rel).max() < 0.015, (photon, paths)


def test_lighting_settings_resolve_to_options():
    base = ["-ab", "1", "-aa", "0.15", "-lr", "3", "-lw", "0.005", "-ap", "<pmap>", "50",
            "-u-"]
    doc = {"lighting": {"method": "photon_map", "photons": 1000000, "bandwidth": 50}}
    opts, build = setting_options(base, doc, {"method": "plan"}, "x.gpm")
    assert opts == [*base[:8], "-ap", "x.gpm", "50", "-u-"]
    assert build == {"photons": 1000000, "bandwidth": 50}
    # deep -ab: no photon map, -lr keeps the plan's specular chain (3 - 1), -lw follows
    opts, build = setting_options(base, doc, {"method": "ambient", "ab": 20}, "x.gpm")
    assert build is None and "-ap" not in opts
    assert opts[opts.index("-ab") + 1] == "20" and opts[opts.index("-lr") + 1] == "22"
    assert float(opts[opts.index("-lw") + 1]) <= 0.5 ** 20 / 10
    opts, build = setting_options(base, doc, {"method": "photon_map", "photons": 5000,
                                              "bandwidth": 7}, "y.gpm")
    assert build == {"photons": 5000, "bandwidth": 7} and opts[opts.index("-ap") + 2] == "7"
    # the paper's options drop the plan's photon map: no -ap, nothing built
    opts, build = setting_options(base, doc, {"method": "plan", "set": {"ab": 3, "ap": None}},
                                  "x.gpm")
    assert build is None and "-ap" not in opts and opts[:2] == ["-ab", "3"]
    # the reference follows the plan's method: deep -ab where the plan has no photon map
    amb = {"lighting": {"method": "ambient"}}
    plain = ["-ab", "5", "-lr", "5", "-lw", "0.001"]
    opts, build = setting_options(plain, amb, {"method": "photon_map", "photons": 5000,
                                               "bandwidth": 7, "or_ambient": 30}, "y.gpm")
    assert build is None and opts[:2] == ["-ab", "30"] and "-ap" not in opts


def test_the_convergence_check_fails_when_the_methods_disagree():
    from radpano.lighting import NotConverged, check_converged
    rows = [{"setting": "converged", "method": "photon_map", "rtrace": "a",
             "points_rel_rmse": 0.0, "points_max_rel": 0.0, "grid_bias": 0.0,
             "grid_rel_rmse": 0.0},
            {"setting": "deep", "method": "ambient", "rtrace": "b", "points_rel_rmse": 0.004,
             "points_max_rel": 0.007, "grid_bias": -0.003, "grid_rel_rmse": 0.01}]
    assert "path tracing" in check_converged(rows, 0.01)
    rows[1]["grid_bias"] = -0.012
    with pytest.raises(NotConverged, match="not converged"):
        check_converged(rows, 0.01)
    rows[1]["grid_bias"], rows[1]["points_rel_rmse"] = 0.0, 0.02
    with pytest.raises(NotConverged):
        check_converged(rows, 0.01)


@pytest.mark.workflow
def test_two_clean_runs_give_the_same_photons_and_pixels(tmp_path):
    """The photon map is reproducible end to end: two clean runs of the sphere (in two
    directories) give byte-identical photon maps and stage A."""
    import os
    if not pmap.isolation(dict(os.environ)):
        pytest.skip("no unprivileged PID namespace here: mkpmap's photons differ run to run")
    env = {**os.environ, "SOURCE_DATE_EPOCH": "1700000000"}
    out = []
    for name in ("one", "two"):
        wd = tmp_path / name
        wd.mkdir()
        cfg = sphere_config(wd, size=16, tiles=1, per_m2=2000)
        r = subprocess.run([SNAKEMAKE, "results/hard/integrating_sphere/A.hdr", "-s",
                            str(ROOT / "Snakefile"), "-d", str(wd), "--cores", "2",
                            "--configfile", str(cfg)], capture_output=True, text=True, env=env)
        assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
        res = wd / "results/hard/integrating_sphere"
        out.append(((res / "pmap/calibrated.gpm").read_bytes(), (res / "A.hdr").read_bytes()))
    assert len(out[0][0]) > 1000
    assert out[0][0] == out[1][0] and out[0][1] == out[1][1]


@pytest.mark.render
def test_the_two_radiances_store_different_photons(sphere_oct, rad_env, tmp_path,
                                                    monkeypatch):
    """Where the two Radiances differ (README, "Radiance built from source"): mkpmap of
    the wheel's 6.0a and of the 6.0.2 built from source, given the same command, each
    reproducible on its own, store different photons (the office's 4.1 M: 4081993 and
    4087330 stored; its calibrated k then differs by 0.05 %). rtrace itself agrees (the
    stage-A render of tests/test_stages.py, without a photon map, is bit-identical)."""
    src_env = radiance_or_skip("source")
    maps = {}
    for name, env in (("wheel", rad_env), ("source", src_env)):
        for run_no in (1, 2):
            d = tmp_path / f"{name}{run_no}"
            d.mkdir()
            monkeypatch.chdir(d)
            r = pmap.build("m.gpm", sphere_oct, 20000, env)
            if not r["reproducible"]:
                pytest.skip("no unprivileged PID namespace here: photons differ every run")
            maps[name, run_no] = (d / "m.gpm").read_bytes()
    assert maps["wheel", 1] == maps["wheel", 2] and maps["source", 1] == maps["source", 2]
    (hw, pw), (hs, ps) = (maps[n, 1].split(b"\n\n", 1) for n in ("wheel", "source"))
    assert hw.split(b"\n")[:3] == hs.split(b"\n")[:3]   # the same command and count
    assert pw != ps
    # a grey sphere lit white: every photon's flux is colourless. The built mkpmap's
    # average is (measured 5.03e-3 in each channel); the wheel's is 0.8 % lower in red
    # and green (4.99e-3, 4.99e-3, 5.03e-3) — within 1 %, but not grey
    def avgflux(h: bytes) -> list[float]:
        line = next(x for x in h.decode().splitlines() if x.startswith("AvgFlux"))
        return [float(v) for v in line.split("[")[1].rstrip("]").split(",")]
    fs, fw = avgflux(hs), avgflux(hw)
    assert max(fs) == min(fs)
    assert max(fw) <= 1.01 * min(fw)
