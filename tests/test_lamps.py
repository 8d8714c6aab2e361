"""Small lamps conserved (radpano/lamps.py, radpano/sunsplat.py, rules/suns.smk): a light
surface no more than small_lamps.max_pixels across is found at parse, hidden from view
rays alone (a large surface of the same material stays in view), sampled from each eye
with its exact solid angle, and added to every stage: its flux in both eyes, the
vertical illuminance of each stage's panorama that of rtrace -I (32 x 32,
hard/small_lamps: four lamps of 1.79e6 cd/m2, a sphere, a square, a ring and a tube)."""
from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import forward_illuminance, read_hdr, rtrace_illuminance
from radpano import lamps, sunsplat
from radpano.footprint import eye_ray_to
from radpano.points import eye_pixel
from radpano.radscene import parse
from radpano.scenefiles import write_scene
from wfutil import merged, smk

W = H = 32
LUM = np.array([0.265, 0.670, 0.065]) * 179
VP = (1.0, 2.0, 1.5)
LED = 1e4                                  # W/sr/m2 (scenes/hard/small_lamps/lamps.rad)

SCENE = """
void light led 0 0 3 1e4 1e4 1e4
void light dim 0 0 3 0 0 0
void spotlight spot 0 0 7 1e4 1e4 1e4 30 1 0 0
void glow lit 0 0 4 1e4 1e4 1e4 0
void alias led2 led
led sphere bulb 0 0 4 4 0 0 0.01
led2 polygon chip 0 0 12 4 -.01 -.01 4 .01 -.01 4 .01 .01 4 -.01 .01
led polygon big 0 0 12 -3 -1 -1 -3 1 -1 -3 1 1 -3 -1 1
dim sphere dark 0 0 4 4 1 0 0.01
spot sphere spotted 0 0 4 4 -1 0 0.01
lit sphere glowing 0 0 4 4 0 1 0.01
led ring disc 0 0 8 0 4 0 0 -1 0 0 0.02
led cylinder tube 0 0 7 0 -4 -.02 0 -4 .02 0.005
"""


# ---------------------------------------------------------------- finding them
def test_find_small_takes_light_surfaces_under_the_limit_only():
    prims = parse(SCENE, "t")
    got = {x.surface: x for x in lamps.find_small(prims, (0, 0, 0), math.radians(1))}
    # the big panel (33 deg), a dark light, a spotlight and a glow stay traced
    assert set(got) == {"sphere bulb", "polygon chip", "ring disc", "cylinder tube"}
    assert got["polygon chip"].material == "led"                   # through the alias
    assert got["sphere bulb"].angle_rad == pytest.approx(0.02 / 4)
    # the limit: 0.3 deg keeps the sphere (0.29 deg) and the square's diagonal (0.40) out
    small = {x.surface for x in lamps.find_small(prims, (0, 0, 0), math.radians(0.3))}
    assert small == {"sphere bulb"}
    assert lamps.find_small(prims, (0, 0, 0), 0.0) == []
    again = lamps.Lamp.from_dict(json.loads(json.dumps(got["ring disc"].as_dict())))
    assert again == got["ring disc"]


def test_hiding_a_lamp_leaves_its_material_on_the_large_surface(tmp_path, rad_env):
    """The square shares `led` (through an alias) with a large panel: hidden, the square
    is not seen (the ray passes to the wall behind) while the panel still is, and the
    point both light receives the same irradiance (the copy is a source for shadow
    rays)."""
    text = SCENE + ("void plastic grey 0 0 5 .5 .5 .5 0 0\n"
                    "grey polygon wall 0 0 12 6 -5 -5 6 -5 5 6 5 5 6 5 -5\n")
    prims = parse(text, "t")
    keys = {x.key for x in lamps.find_small(prims, (0, 0, 0), math.radians(1))}
    hidden = lamps.hide_surfaces(prims, keys)
    assert sum(p.type == "illum" for p in hidden) == 1              # one copy of `led`
    vals = {}
    for name, ps in (("visible", prims), ("hidden", hidden)):
        (tmp_path / f"{name}.rad").write_text(write_scene(ps))
        oct_ = tmp_path / f"{name}.oct"
        with open(oct_, "wb") as fo:
            subprocess.run(["oconv", str(tmp_path / f"{name}.rad")], stdout=fo, env=rad_env,
                           check=True)
        out = subprocess.run(["rtrace", "-h", "-ab", "0", str(oct_)],
                             input="0 0 0 1 0 0\n0 0 0 -1 0 0\n", capture_output=True,
                             text=True, env=rad_env, check=True).stdout.split()
        # (off the line through the lamps to the panel's centre: a hidden lamp passes
        # shadow rays aimed at another source, as an illum does, where a light stops them)
        irr = subprocess.run(["rtrace", "-h", "-I", "-ab", "0", "-dj", "0", "-ds", ".02",
                              str(oct_)], input="5.99 2 2 -1 0 0\n", capture_output=True,
                             text=True, env=rad_env, check=True).stdout.split()
        vals[name] = (float(out[0]), float(out[3]), float(irr[0]))
    assert vals["visible"][0] == pytest.approx(LED)                 # the sphere ahead
    assert vals["hidden"][0] < 0.01 * LED                           # the wall behind it
    assert vals["hidden"][1] == pytest.approx(LED)                  # the panel, in view
    assert vals["hidden"][2] == pytest.approx(vals["visible"][2], rel=1e-3)
    assert vals["visible"][2] > 100                                # the panel's light


# ---------------------------------------------------------------- their solid angles
def rect_on_axis(a: float, b: float, d: float) -> float:
    """A rectangle a x b seen on its axis from d: 4 asin(ab / √((a²+4d²)(b²+4d²)))."""
    return 4 * math.asin(a * b / math.sqrt((a * a + 4 * d * d) * (b * b + 4 * d * d)))


@settings(max_examples=40, deadline=None)
@given(st.floats(0.01, 2), st.floats(0.01, 2), st.floats(0.05, 10))
def test_polygon_solid_angle_is_the_rectangles_closed_form(a, b, d):
    v = np.array([[d, -a / 2, -b / 2], [d, a / 2, -b / 2], [d, a / 2, b / 2],
                  [d, -a / 2, b / 2]])
    assert lamps.polygon_solid_angle((0, 0, 0), v) == pytest.approx(rect_on_axis(a, b, d),
                                                                   rel=1e-9)
    assert lamps.polygon_solid_angle((0, 0, 0), v[::-1]) == pytest.approx(
        rect_on_axis(a, b, d), rel=1e-9)                           # either winding


def lamp_of(text: str, max_deg: float = 10) -> lamps.Lamp:
    found = lamps.find_small(parse("void light led 0 0 3 1 1 1\n" + text, "t"), (0, 0, 0),
                             math.radians(max_deg))
    assert len(found) == 1
    return found[0]


@pytest.mark.parametrize("text, omega", [
    # a disc on its axis: 2π(1 − d/√(d² + r²))
    ("led ring r 0 0 8 3 0 0 -1 0 0 0 0.02", 2 * math.pi * (1 - 3 / math.hypot(3, 0.02))),
    # an annulus: the outer disc less the inner
    ("led ring r 0 0 8 3 0 0 -1 0 0 0.01 0.02",
     2 * math.pi * (3 / math.hypot(3, 0.01) - 3 / math.hypot(3, 0.02))),
    # a sphere: the cap of half-angle asin(r/d)
    ("led sphere s 0 0 4 3 0 0 0.02", 2 * math.pi * (1 - math.sqrt(1 - (0.02 / 3) ** 2))),
    # a square seen on its axis
    ("led polygon p 0 0 12 3 -.01 -.01 3 .01 -.01 3 .01 .01 3 -.01 .01",
     rect_on_axis(0.02, 0.02, 3)),
    # a cylinder broadside, far: its silhouette 2rL/d² (to (r/d)²)
    ("led cylinder c 0 0 7 3 0 -.02 3 0 .02 0.005", 2 * 0.005 * 0.04 / 9),
])
def test_each_shapes_samples_hold_its_solid_angle(text, omega):
    lamp = lamp_of(text)
    s = lamps.eye_samples(lamp, (0, 0, 0), 96)
    assert s["omega"].sum() == pytest.approx(omega, rel=2e-3 if "cylinder" in text else 1e-4)
    assert len(s["omega"]) >= lamps.LEAST * 0.9 and (s["omega"] > 0).all()
    d = np.asarray(s["directions"])
    assert np.allclose(np.linalg.norm(d, axis=1), 1)
    # every sample's ray meets the lamp: it points within the lamp's angle of its centre
    c = np.array(lamp.centre) / np.linalg.norm(lamp.centre)
    assert (np.degrees(np.arccos(np.clip(d @ c, -1, 1))) <= math.degrees(lamp.angle_rad)).all()


def test_a_lamp_seen_edge_on_or_from_behind_keeps_its_projected_size():
    lamp = lamp_of("led polygon p 0 0 12 3 -.01 -.01 3 .01 -.01 3 .01 .01 3 -.01 .01")
    oblique = lamps.eye_samples(lamp, (3 - 3 * math.cos(1.2), 3 * math.sin(1.2), 0), 96)
    # the square turned 1.2 rad from the eye: cos(1.2) of its face-on solid angle, to 1e-3
    assert oblique["omega"].sum() == pytest.approx(rect_on_axis(.02, .02, 3) * math.cos(1.2),
                                                   rel=2e-3)
    behind = lamps.eye_samples(lamp, (6, 0, 0), 96)
    assert behind["omega"].sum() == pytest.approx(rect_on_axis(.02, .02, 3), rel=1e-4)


def test_a_flat_lamps_share_of_each_cell_is_the_directions_that_meet_it():
    """lamps.overlaps of a square 0.6 m across, 1 m away and turned 50 deg, on a 64-wide
    grid (5.6 deg cells, ~40 of them): a cell the square covers whole holds that cell's
    solid angle to 0.5 % (exact: cell_solid_angles); the cells partly covered hold the
    rest of the square's exact solid angle; none lies outside the square's directions."""
    t = math.radians(50)
    c, n = np.array([1.0, 0.2, 0.1]), np.array([-math.cos(t), -math.sin(t), 0.0])
    u = np.array([-n[1], n[0], 0.0])
    w = np.array([0.0, 0.0, 1.0])
    v = np.array([c + 0.3 * (a * u + b * w) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    width = half = 64
    over = lamps.overlaps("polygon", v.ravel(), (0, 0, 0), width, half, 0.0)
    om = sunsplat.cell_solid_angles(width, half)
    total = lamps.polygon_solid_angle((0, 0, 0), v)
    assert sum(over.values()) == pytest.approx(total, rel=1e-9)

    def corners_in(r: int, cc: int) -> int:
        """How many of the cell's four corner directions meet the square."""
        k = 0
        for alt in (((half - r) / half - 0.5) * math.pi, ((half - r - 1) / half - 0.5) * math.pi):
            for az in (2 * math.pi * ((width - 1) / 2 - cc + s) / width for s in (0.5, -0.5)):
                d = np.array([math.cos(alt) * math.cos(az), math.cos(alt) * math.sin(az),
                              math.sin(alt)])
                p = d * (c @ n) / (d @ n) - c
                k += abs(p @ u) <= 0.3 and abs(p @ w) <= 0.3
        return k
    full = [key for key in over if corners_in(*key) == 4]
    assert len(full) >= 10
    for key in full:
        assert over[key] == pytest.approx(om[key[0]], rel=5e-3), key
    assert all(corners_in(*key) > 0 or over[key] < om[key[0]] for key in over)


def test_a_tubes_share_is_its_silhouette():
    """A cylinder (no closed form but far away: its silhouette 2rL/d²) by lamps.overlaps
    (directions that meet it) and by its samples (its side's dA cos θ / d²) agree."""
    fargs = (3, 0, -.02, 3, 0, .02, 0.005)
    over = lamps.overlaps("cylinder", fargs, (0, 0, 0), 4096, 2048, 0.0)
    lamp = lamp_of("led cylinder c 0 0 7 " + " ".join(map(str, fargs)))
    smp = lamps.eye_samples(lamp, (0, 0, 0), 4096)
    assert sum(over.values()) == pytest.approx(2 * 0.005 * 0.04 / 9, rel=5e-3)
    assert sum(over.values()) == pytest.approx(smp["omega"].sum(), rel=5e-3)


def test_sampled_cells_hold_the_samples_flux():
    """A flat lamp's additions over a grid: Σ addition x cell solid angle is Σ omega x
    difference of its samples (both its exact solid angle times the difference), in both
    eyes, and the cells lie round its direction."""
    lamp = lamp_of("led polygon p 0 0 12 3 -.05 -.05 3 .05 -.05 3 .05 .05 3 -.05 .05")
    doc = {"samples": 0, "suns": [], "lamps": [{"surface": lamp.surface, "type": lamp.type,
                                                 "fargs": list(lamp.fargs), "eyes": {}}]}
    for i, eye in enumerate(("left", "right")):
        o, _ = eye_ray_to(lamp.centre, (0, 0, 0), 0.064, 0, 0, eye)
        s = lamps.eye_samples(lamp, o, 64)
        doc["lamps"][0]["eyes"][eye] = {"origin": o.tolist(),
                                        "directions": s["directions"].tolist(),
                                        "omega": s["omega"].tolist(),
                                        "difference": [[1e4 * (i + 1)] * 3] * len(s["omega"])}
    adds = sunsplat.cell_additions(doc, 64, 64, 0.0)
    assert np.allclose(sunsplat.flux(adds, 64, 64), sunsplat.samples_flux(doc), rtol=1e-9)
    assert {(r // 32, r % 32, c) for r, c in adds} <= {(e, r, c) for e in (0, 1)
                                                        for r in (15, 16) for c in (31, 32)}
    assert max(v.max() for v in adds.values()) <= 2e4 * (1 + 1e-9)


# ---------------------------------------------------------------- through the workflow
@pytest.fixture(scope="module")
def lamp_run(tmp_path_factory):
    wd = tmp_path_factory.mktemp("lamps")
    cfg = merged(scene="hard/small_lamps", calibration={"enabled": False, "samples": 1},
                 validation={"max_rmse": 1e12, "stage_spread": 100.0})
    p = smk(wd, cfg, "all")
    assert p.returncode == 0, p.out[-3000:]
    return wd / "results/hard/small_lamps"


def omega_rows() -> np.ndarray:
    return sunsplat.cell_solid_angles(W, H // 2)


def exact_solid_angles() -> float:
    """The four lamps' solid angles from the viewpoint (closed forms, the ring's as a
    disc seen off-axis by its projected area: its 1.5 cm at 4 m, to 1e-4)."""
    d_bulb = math.dist(VP, (4.0, 2.3, 1.6))
    bulb = 2 * math.pi * (1 - math.sqrt(1 - (0.01 / d_bulb) ** 2))

    def flat(centre, area):
        v = np.subtract(centre, VP)
        return area * abs(v[0]) / np.linalg.norm(v) ** 3         # normals along X
    chip = flat((4.995, 1.6, 1.3), 0.02 * 0.02)
    spot = flat((4.995, 2.0, 1.9), math.pi * 0.015 ** 2)
    v = np.subtract((4.0, 1.5, 1.5), VP)
    tube = 2 * 0.005 * 0.04 * math.hypot(v[0], v[1]) / np.linalg.norm(v) ** 3
    return bulb + chip + spot + tube


@pytest.mark.workflow
def test_the_parse_finds_the_four_lamps_and_the_octrees_hide_them(lamp_run):
    doc = json.loads((lamp_run / "suns/samples.json").read_text())
    assert sorted(x["surface"] for x in doc["lamps"]) == [
        "cylinder filament", "polygon chip", "ring spot", "sphere bulb"]
    assert doc["suns"] == []
    plan = json.loads((lamp_run / "plan.json").read_text())["conserved"]
    assert plan["suns"] == [] and plan["max_pixels"] == 1.0
    assert sorted(x["surface"] for x in plan["lamps"]) == sorted(
        x["surface"] for x in doc["lamps"])
    assert all(0.3 < x["angle_deg"] < 0.8 for x in plan["lamps"])       # 0.38-0.75
    log = (lamp_run / "logs/octree_calibrated.log").read_text()
    assert "4 lamp surface(s)" in log
    assert "lamp surface" not in (lamp_run / "logs/octree_nominal_visible.log").read_text()
    # each eye's samples: the LED's radiance less the wall's, times its solid angle
    f = sunsplat.samples_flux(doc) @ LUM / 179
    assert f == pytest.approx([LED * exact_solid_angles()] * 2, rel=0.01)


@pytest.mark.workflow
@pytest.mark.parametrize("stage", list("ABCDEF"))
def test_each_stage_holds_the_lamps_flux_in_both_eyes(lamp_run, rad_env, stage):
    pic = read_hdr(lamp_run / f"{stage}.hdr", rad_env) @ LUM
    nosun = read_hdr(lamp_run / "nosun" / f"{stage}.hdr", rad_env) @ LUM
    om = omega_rows()
    want = sunsplat.samples_flux(json.loads((lamp_run / "suns/samples.json").read_text())) @ LUM
    for eye in (0, 1):
        got = float(((pic - nosun)[eye * 16:(eye + 1) * 16] * om[:, None]).sum())
        assert got == pytest.approx(want[eye], rel=0.01), (stage, eye)


@pytest.mark.workflow
def test_stage_a_holds_each_lamp_in_the_pixel_that_sees_it(lamp_run, rad_env):
    """Stage A's pixel that sees each lamp (points.eye_pixel of its centre) adds, over
    its solid angle, most of that lamp's flux (a lamp straddling two pixels splits its
    flux; the pixel and its eight neighbours hold all of it)."""
    add = read_hdr(lamp_run / "A.hdr", rad_env) @ LUM - \
        read_hdr(lamp_run / "nosun/A.hdr", rad_env) @ LUM
    om = omega_rows()
    doc = json.loads((lamp_run / "suns/samples.json").read_text())
    per_pixel: dict[tuple[int, int], float] = {}
    for lamp in doc["lamps"]:
        for i, eye in enumerate(("left", "right")):
            e = lamp["eyes"][eye]
            flux = float((np.maximum(np.asarray(e["difference"]), 0) @ LUM
                          * np.asarray(e["omega"])).sum())
            r, c = eye_pixel(tuple(lamp["centre"]), VP, W, H, 0.064, 0, 0, eye)
            per_pixel[(r, c)] = per_pixel.get((r, c), 0.0) + flux
    for (r, c), flux in per_pixel.items():
        near = sum(add[rr, cc % W] * om[rr % 16] for rr in range(r - 1, r + 2)
                   for cc in range(c - 1, c + 2) if rr // 16 == r // 16)
        assert add[r, c] * om[r % 16] > 0.3 * flux, (r, c)
        assert near >= 0.99 * flux, (r, c)
    for eye in (0, 1):
        got = float((add[eye * 16:(eye + 1) * 16] * om[:, None]).sum())
        mine = sum(f for (r, _c), f in per_pixel.items() if r // 16 == eye)
        assert got == pytest.approx(mine, rel=0.01)


@pytest.mark.workflow
@pytest.mark.parametrize("stage", list("ABCDEF"))
def test_vertical_illuminance_of_each_stage_is_rtraces(lamp_run, rad_env, stage):
    """The cosine-weighted sum over the hemisphere ahead (+X) of each eye's panorama
    against rtrace -I at the viewpoint facing +X (the lamps: 90 % of it)."""
    ev = rtrace_illuminance(lamp_run, "1 2 1.5 1 0 0", rad_env)
    pic = read_hdr(lamp_run / f"{stage}.hdr", rad_env) @ LUM
    for eye, got in enumerate(forward_illuminance(pic)):
        assert got == pytest.approx(ev, rel=0.02), (stage, eye, got, ev)


@pytest.mark.workflow
def test_small_lamps_are_stable(lamp_run, rad_env):
    """No NaN, no negative, no pixel above the LED's luminance, none of a stage darker
    than without the lamps."""
    for stage in "ABCDEF":
        rgb = read_hdr(lamp_run / f"{stage}.hdr", rad_env)
        lum = rgb @ LUM
        assert np.isfinite(rgb).all() and rgb.min() >= 0, stage
        assert lum.max() <= LED * 179 * 1.001, stage
        nosun = read_hdr(lamp_run / "nosun" / f"{stage}.hdr", rad_env) @ LUM
        assert (lum >= nosun * (1 - 1 / 128)).all(), stage


@pytest.mark.workflow
def test_glare_sees_the_lamps(lamp_run, rad_env):
    """Glare by gaze direction (rules/glare.smk) from the final stage: looking ahead (+X),
    the fisheye eq2fish extracts gives evalglare the vertical illuminance rtrace -I gives
    at the viewpoint, to 2 % in each eye (the lamps conserved: without them it would be
    a tenth), and a glare source ahead; looking back (-X) at the dim room, less than a
    fifth of it."""
    from radpano import glare
    ev = rtrace_illuminance(lamp_run, "1 2 1.5 1 0 0", rad_env)
    rows = {(r["eye"], r["azimuth_deg"]): r for r in glare.read_table(lamp_run / "glare.csv")}
    doc = json.loads((lamp_run / "glare.json").read_text())
    for eye in ("left", "right"):
        assert rows[(eye, 0.0)]["ev_lx"] == pytest.approx(ev, rel=0.02), eye
        assert rows[(eye, 180.0)]["ev_lx"] < 0.2 * ev
        ahead = next(d for d in doc["eyes"][eye] if d["azimuth_deg"] == 0.0)
        assert any(s["direction"][0] > 0.95 for s in ahead["sources"]), ahead["sources"]
