"""Stage V at any size (issues 36 and 28): a stage's pixel against the luminance traced
over that stage's own footprint (radpano/footprint.py). A point one pixel from a dark
edge passes at 48², 64², 96² and 128², for one-ray and filtered stages alike; a stage
that is really wrong (its picture scaled by 1.2) fails at each size."""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import tool
from radpano import footprint as fpm
from radpano import points as pts
from radpano import validation

VP = (2.0, 1.5, 1.5)
VIEW = {"ipd": 0.06, "ex": 0.0, "ez": 0.0}
OPTS = ["-ab", "0", "-u-"]
# the east wall: black for y < 1.5, a uniform glowing panel above (flat to the last bit,
# so a 20 % error shows even in a one-ray stage); a point at the edge, one on the panel
SCENE = """void plastic grey
0
0
5 .5 .5 .5 0 0
void plastic black
0
0
5 .02 .02 .02 0 0
void glow panel
0
0
4 1 1 1 0
!genbox grey room 4 3 3 -i
black polygon dark_half
0
0
12 3.99 0 0  3.99 1.5 0  3.99 1.5 3  3.99 0 3
panel polygon bright_half
0
0
12 3.99 1.5 0  3.99 1.5 3  3.99 3 3  3.99 3 0
"""


@pytest.fixture(scope="module")
def edge_scene(tmp_path_factory, rad_env) -> Path:
    d = tmp_path_factory.mktemp("edge")
    (d / "scene.rad").write_text(SCENE)
    with open(d / "scene.oct", "wb") as fo:
        subprocess.run(["oconv", "-f", "scene.rad"], cwd=d, env=rad_env, stdout=fo, check=True)
    return d


def render(d: Path, w: int, h: int, factor: int, jitter: float, env) -> Path:
    """A stage's render: eqrays (jittered at `factor` x) through rtrace."""
    out = d / f"r{w}_{factor}_{jitter}.hdr"
    rays = subprocess.run([tool("eqrays"), "-x", str(w * factor), "-y", str(h * factor),
                           "-vp", *map(str, VP), "-j", str(jitter), "-seed", "1", "-ff"],
                          capture_output=True, check=True).stdout
    with open(out, "wb") as fo:
        subprocess.run(["rtrace", "-ffc", "-x", str(w * factor), "-y", str(h * factor),
                        *OPTS, str(d / "scene.oct")], input=rays, stdout=fo, env=env,
                       check=True)
    return out


def stage_picture(d: Path, stage: str, w: int, h: int, env) -> Path:
    if stage == "A":
        return render(d, w, h, 1, 0.0, env)
    if stage == "B":
        return render(d, w, h, 1, 1.2, env)
    big = render(d, w, h, 3, 1.2, env)
    out = d / f"E{w}.hdr"
    with open(out, "wb") as fo:
        subprocess.run([tool("gaussfilt"), "-x", f"/{3}", "-y", f"/{3}", "-r", "0.55",
                        "-stack", "2", "-wrap", str(big)], stdout=fo, check=True)
    return out


FP = {"A": (1, None, 0.0, False), "B": (1, None, 1.2, False), "E": (3, 0.55, 1.2, False)}


def edge_points(w: int) -> list[pts.Point]:
    """The pixel of the left eye (0.03 m to +Y of the neck) whose centre is nearest the
    edge (y = 1.5): its footprint holds both sides; and a point in the white half."""
    eye_y = VP[1] + VIEW["ipd"] / 2
    az_edge = math.atan2(1.5 - eye_y, 3.99 - VP[0])
    col = round((w - 1) / 2 - az_edge * w / (2 * math.pi))
    a = 2 * math.pi * ((w - 1) / 2 - col) / w
    near = (3.99, eye_y + (3.99 - VP[0]) * math.tan(a), VP[2])
    return [pts.Point("edge", near, None, "next to the dark half"),
            pts.Point("flat", (3.99, 2.3, 1.2), None, "white")]


def check_stage(d, stage, picture, w, h, env, scale=1.0):
    plist = edge_points(w)
    pixels = {p.name: pts.eye_pixel(p.pos, VP, w, h, 0.06, 0.0, 0.0, "left") for p in plist}
    fp = fpm.stage_footprint(stage, *FP[stage][:3], samples=64, seed=1,
                             one_ray=FP[stage][3])
    traced = fpm.trace_footprints(str(d / "scene.oct"), None, pixels, [fp], (w, h), VP,
                                  VIEW, 0.0, OPTS, env)[stage]
    image = pts.image_luminance(picture, plist, VP, 0.06, 0.0, 0.0, env)
    image = {k: v * scale for k, v in image.items()}
    s = validation.write_table(d / "v.csv", d / "v.json", stage,
                               {p.name: None for p in plist}, image,
                               {k: v["mean"] for k, v in traced.items()}, traced,
                               25.0, 0.03, 4)
    return s


@pytest.mark.parametrize("size", [48, 64, 96, 128])
def test_a_point_next_to_an_edge_passes_and_a_wrong_stage_fails(edge_scene, rad_env, size):
    w = h = size
    for stage in "ABE":
        pic = stage_picture(edge_scene, stage, w, h, rad_env)
        s = check_stage(edge_scene, stage, pic, w, h, rad_env)
        edge = s["points"]["edge"]
        # the edge point's footprint holds both sides (the check is not trivially flat)
        if stage != "A":
            assert edge["footprint_std"] > 0.05 * edge["footprint"], (stage, edge)
        assert s["passed"], (stage, size, s["points"])
        wrong = check_stage(edge_scene, stage, pic, w, h, rad_env, scale=1.2)
        assert not wrong["passed"] and "flat" in wrong["disagree"], (stage, size, wrong)
        with pytest.raises(validation.ValidationFailed, match="point flat: the pixel reads"):
            validation.check(wrong)
    # (which picture a stage's validation read is not a statistical question: the
    # workflow test checks each table names its own stage's picture)


def test_pixel_ray_is_eqrays_ray():
    """footprint.pixel_ray at pixel centres gives eqrays' rays (both eyes, the forward
    azimuth, the eye offsets) to the 9 digits eqrays prints."""
    w, h = 16, 8
    out = subprocess.run([tool("eqrays"), "-x", str(w), "-y", str(h), "-vp", "1", "2", "3",
                          "-ipd", "0.06", "-ex", "0.01", "-ez", "0.02", "-az", "30", "-fa"],
                         capture_output=True, text=True, check=True).stdout
    rays = np.array([[float(x) for x in ln.split()] for ln in out.splitlines() if ln.strip()])
    for r in range(h):
        for c in range(w):
            eye = "left" if r < h // 2 else "right"
            o, d = fpm.pixel_ray(r % (h // 2), c, w, h, (1, 2, 3), 0.06, 0.01, 0.02, 30, eye)
            assert np.allclose(rays[r * w + c], [*o, *d], atol=2e-8), (r, c)


def test_footprint_weights_and_effective_samples():
    """The footprint's density is the stage's Gaussian over its subpixels convolved with
    the jitter box: its variance per axis is Σw s²/Σw + (jitter/N)²/12 (a hand value for
    D's factor 3, radius 0.6); n_eff is Kish's (Σw)²/Σw² squared (two axes); A is one
    ray at the centre; B's box is jitter pixels wide."""
    s = np.array([k / 3 for k in range(-7, 8)])          # subpixel centres, N = 3
    w = np.exp(-s * s / 0.36)
    var = (w * s * s).sum() / w.sum() + (1.2 / 3) ** 2 / 12
    fp = fpm.stage_footprint("D", 3, 0.6, 1.2, samples=20000, seed=3)
    assert fp.offsets.var(axis=0) == pytest.approx([var, var], rel=0.03)
    assert fp.n_eff == pytest.approx((w.sum() ** 2 / (w * w).sum()) ** 2, rel=1e-3)
    a = fpm.stage_footprint("A", 1, None, 0.0)
    assert a.offsets.tolist() == [[0.0, 0.0]] and a.n_eff == 1
    b = fpm.stage_footprint("B", 1, None, 1.2, samples=64)
    assert np.abs(b.offsets).max() < 0.6 and b.offsets.var(axis=0) == pytest.approx(
        [0.12, 0.12], rel=0.05)
    assert fpm.stage_footprint("F", 3, 0.55, 1.2, one_ray=True).n_eff == 1


def test_limits():
    """limit: the floor or sigmas standard errors; a one-ray pixel anywhere in its
    footprint's range (a single jittered ray lands on either side of an edge)."""
    fp = {"mean": 100.0, "std": 40.0, "min": 10.0, "max": 150.0, "samples": 64, "n_eff": 1.0}
    assert fpm.limit(fp, 0.03, 4) == pytest.approx(4 * 40 * math.sqrt(1 + 1 / 64))
    assert fpm.within(11.0, fp, 0.03, 0) and not fpm.within(9.0, fp, 0.03, 0)
    many = {**fp, "n_eff": 16.0}
    assert not fpm.within(11.0, many, 0.03, 4)       # 16 samples cannot all sit on one side
    flat = {**fp, "std": 0.0, "min": 100.0, "max": 100.0, "n_eff": 16.0}
    assert fpm.within(103.0, flat, 0.03, 4) and not fpm.within(103.1, flat, 0.03, 4)


def test_an_exterior_gets_sample_points_on_the_sky(tmp_path, rad_env):
    """Outdoors most directions meet no surface: where a distant source shines (the sky)
    the direction keeps a point far out along it, the same pixel for either eye."""
    (tmp_path / "s.rad").write_text(
        "void glow skyglow\n0\n0\n4 1 1 1 0\nskyglow source sky\n0\n0\n4 0 0 1 180\n"
        "void plastic grey\n0\n0\n5 .3 .3 .3 0 0\n"
        "grey polygon ground\n0\n0\n12 -50 -50 0  50 -50 0  50 50 0  -50 50 0\n")
    with open(tmp_path / "s.oct", "wb") as fo:
        subprocess.run(["oconv", "-f", "s.rad"], cwd=tmp_path, env=rad_env, stdout=fo,
                       check=True)
    plist, skipped = pts.sample_points(tmp_path / "s.oct", (0, 0, 1.6), ["-ab", "1"], rad_env,
                                       (8, 5), 0.1, (64, 64))
    sky = [p for p in plist if p.surface == "distant source (sky)"]
    assert len(sky) >= 8 and all(p.pos[2] > 1e5 for p in sky)
    for p in sky:
        assert pts.eye_pixel(p.pos, (0, 0, 1.6), 64, 64, 0.06, 0, 0, "left")[1] == \
            pts.eye_pixel(p.pos, (0, 0, 1.6), 64, 64, 0.06, 0, 0, "right")[1]
    assert any(p.surface == "sample direction" for p in plist)       # the ground


TEXTURE = """void brightfunc checks
2 "if(sin(PI*Py*16)*sin(PI*Pz*16), 1, .15)" .
0
0
checks plastic tiled
0
0
5 .8 .8 .8 0 0
void plastic grey
0
0
5 .5 .5 .5 0 0
void light panel
0
0
3 5 5 5
!genbox grey room 4 3 3 -i
tiled polygon wall
0
0
12 3.99 0 0  3.99 3 0  3.99 3 3  3.99 0 3
panel polygon ceiling_light
0
0
12 1 .5 2.99  1 2.5 2.99  3 2.5 2.99  3 .5 2.99
"""


@pytest.mark.parametrize("size", [48, 96])
def test_a_textured_wall_passes_where_the_stages_agree(tmp_path, rad_env, size):
    """A wall tiled in 6 cm checks (a pattern finer than a pixel at these sizes): no point
    on it is flat, every stage's pixel there is a mix of its footprint's checks, and every
    stage agrees with its own footprint's trace. A 1.2 x error still fails stage A (its
    footprint is its own centre ray); in B and E it is within what their few samples of
    a texture this coarse can tell (their limits are the checks' spread), as it should be."""
    d = tmp_path
    (d / "scene.rad").write_text(TEXTURE)
    with open(d / "scene.oct", "wb") as fo:
        subprocess.run(["oconv", "-f", "scene.rad"], cwd=d, env=rad_env, stdout=fo, check=True)
    plist = [pts.Point(f"t{i}", (3.99, y, z), None, "checks")
             for i, (y, z) in enumerate([(1.1, 1.2), (1.9, 1.0), (1.4, 1.9), (2.2, 1.6)])]
    for stage in "ABE":
        pic = stage_picture(d, stage, size, size, rad_env)
        pixels = {p.name: pts.eye_pixel(p.pos, VP, size, size, 0.06, 0, 0, "left")
                  for p in plist}
        fp = fpm.stage_footprint(stage, *FP[stage][:3], samples=64, seed=1)
        traced = fpm.trace_footprints(str(d / "scene.oct"), None, pixels, [fp], (size, size),
                                      VP, VIEW, 0.0, OPTS, rad_env)[stage]
        image = pts.image_luminance(pic, plist, VP, 0.06, 0.0, 0.0, rad_env)
        if stage != "A":
            assert all(v["std"] > 0.2 * v["mean"] for v in traced.values()), traced
        for scale, ok in ((1.0, True), (1.2, False)):
            s = validation.write_table(d / "v.csv", d / "v.json", stage,
                                       {p.name: None for p in plist},
                                       {k: v * scale for k, v in image.items()},
                                       {k: v["mean"] for k, v in traced.items()}, traced,
                                       25.0, 0.03, 4)
            if ok or stage == "A":
                assert s["passed"] == ok, (stage, size, scale, s["points"])
