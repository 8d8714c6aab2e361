"""Suns conserved (radpano/sunsplat.py, rules/suns.smk): hidden from view rays, lit as
before, and added to every stage by its share of each pixel — its flux held in both eyes,
the vertical illuminance of each stage's panorama that of rtrace -I, and nothing unstable
(32 x 32, hard/sun_window: a 1e9 cd/m2 sun through glass)."""
from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import forward_illuminance, read_hdr, rtrace_illuminance
from radpano import hdrio, sunsplat
from radpano.radscene import parse
from wfutil import merged, smk

W = H = 32
LUM = np.array([0.265, 0.670, 0.065]) * 179


# ---------------------------------------------------------------- the disc
@settings(max_examples=25, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.05, 1), st.floats(0.1, 5))
def test_disc_samples_cover_the_cap_evenly(x, y, z, angle):
    d = np.array([x, y, z]) / math.sqrt(x * x + y * y + z * z)
    dirs = sunsplat.disc_directions(d, angle, 256)
    cos = dirs @ d
    a = math.radians(angle) / 2
    assert np.allclose(np.linalg.norm(dirs, axis=1), 1)
    assert cos.min() >= math.cos(a) - 1e-12                       # all inside the cap
    # equal solid angles: 1 - cos is uniform on [0, 1 - cos a] (a stratified grid)
    u = np.sort((1 - cos) / (1 - math.cos(a)))
    assert np.abs(u - (np.arange(256) + 0.5) / 256).max() < 1.0 / 16 + 1e-9
    mean = dirs.mean(axis=0)
    assert np.degrees(np.arccos(min(1, mean @ d / np.linalg.norm(mean)))) < angle / 100


def test_sample_count_follows_the_finest_grid():
    assert sunsplat.sample_count(0.533, 96) == 1024              # the least
    n = sunsplat.sample_count(0.533, 17280)                     # 5760 x 3: ~520 cells
    assert n > 16 * 500 and math.isqrt(n) ** 2 == n


def fake_samples(direction, eyes_value, n=400):
    """A sun's samples of constant difference (each eye's own)."""
    dirs = sunsplat.disc_directions(direction, 0.533, n)
    omega_each = sunsplat.cap_solid_angle(0.533) / n
    return {"samples": n, "suns": [{"material": "solar", "surface": "source sun",
                                     "direction": list(direction), "angle_deg": 0.533,
                                     "samples": n, "omega_sr": omega_each, "eyes": {
        e: {"directions": dirs.tolist(), "difference": [list(eyes_value[i])] * n}
        for i, e in enumerate(("left", "right"))}}]}


@pytest.mark.parametrize("width", [32, 96, 1024])
def test_cells_hold_the_samples_flux(width):
    s = fake_samples([0.8, 0.3, 0.52], [(1e6, 2e6, 3e6), (4e6, 5e6, 6e6)])
    adds = sunsplat.cell_additions(s, width, width, 10.0)
    assert np.allclose(sunsplat.flux(adds, width, width), sunsplat.samples_flux(s), rtol=1e-9)
    half = width // 2
    assert {r // half for r, _ in adds} == {0, 1}                  # both eyes
    # no cell above the sun's own radiance (its share of the cell at most the cell)
    assert max(v.max() for v in adds.values()) <= 6e6 * (1 + 1e-9)


@pytest.mark.parametrize("width", [64, 5760 * 3])
def test_the_discs_share_of_each_cell_is_exact(width):
    """disc_overlaps against the same count on a grid four times finer: each cell's share
    within 1 % of the cell (a disc's edge cell at 17280 wide, ~600 cells: 0.3 %), the
    total exact; a cell inside the disc holds its whole solid angle."""
    d = np.array([0.9, -0.3, 0.3])
    d /= np.linalg.norm(d)
    half = width // 2
    over = sunsplat.disc_overlaps(d, 0.533, width, half, 0.0)
    cap = sunsplat.cap_solid_angle(0.533)
    assert sum(over.values()) == pytest.approx(cap, rel=1e-12)
    fine = sunsplat.disc_overlaps(d, 0.533, width, half, 0.0, n=192)
    om = sunsplat.cell_solid_angles(width, half)
    worst = max(abs(over.get(k, 0) - fine.get(k, 0)) / om[k[0]] for k in {*over, *fine})
    assert worst < 0.01
    if width > 1000:
        full = [k for k, v in fine.items() if v > 0.999 * om[k[0]]]
        assert full and all(over[k] == pytest.approx(om[k[0]], rel=0.02) for k in full)


def test_filtered_stages_keep_the_flux_and_spread_round_the_sun(rad_env):
    """Through gaussfilt (E's 3x, R 0.55) the additions keep the cells' flux (scaled:
    the gathered weights alone would change it by the sun's phase) and peak at the sun's
    pixel; the same at the seam (wrapped)."""
    tools = str(__import__("conftest").ROOT / "build" / "bin")
    for direction in ([0.8, 0.3, 0.52], [-1.0, 0.001, 0.05]):        # -X: the seam
        s = fake_samples(direction, [(1e6, 1e6, 1e6), (1e6, 1e6, 1e6)])
        cmd = f"{tools}/gaussfilt -stack 2 -wrap -x /3 -y /3 -r 0.55"
        adds = sunsplat.stage_additions(s, 64, 64, 0.0, 3, cmd, 3.2, rad_env)
        assert np.allclose(sunsplat.flux(adds, 64, 64), sunsplat.samples_flux(s), rtol=1e-6)
        cells = sunsplat.cell_additions(s, 64, 64, 0.0)
        for eye in (0, 1):
            mine = {k: v for k, v in adds.items() if k[0] // 32 == eye}
            top = max(mine, key=lambda k: mine[k][0])
            assert top in {k for k in cells if k[0] // 32 == eye}, (top, cells.keys())
            assert all(v.min() >= 0 for v in mine.values())


# ---------------------------------------------------------------- hidden, still lighting
def test_a_hidden_sun_lights_the_floor_and_is_not_seen(tmp_path, rad_env):
    text = ("void light solar 0 0 3 1e6 1e6 1e6\nsolar source sun 0 0 4 .5 0 .866 .5\n"
            "void glow sky_glow 0 0 4 10 10 10 0\nsky_glow source sky 0 0 4 0 0 1 180\n"
            "void plastic grey 0 0 5 .5 .5 .5 0 0\n"
            "grey polygon floor 0 0 12 -5 -5 0 5 -5 0 5 5 0 -5 5 0\n")
    prims = parse(text, "t")
    hidden = sunsplat.hide(prims, {"solar"})
    assert [p.type for p in hidden][0] == "illum" and hidden[0].sargs == ["void"]
    vals = {}
    for name, ps in (("visible", prims), ("hidden", hidden)):
        (tmp_path / f"{name}.rad").write_text("".join(
            f"{p.modifier} {p.type} {p.name} {len(p.sargs)} {' '.join(p.sargs)} 0 "
            f"{len(p.fargs)} {' '.join(str(x) for x in p.fargs)}\n" for p in ps))
        oct_ = tmp_path / f"{name}.oct"
        with open(oct_, "wb") as fo:
            subprocess.run(["oconv", str(tmp_path / f"{name}.rad")], stdout=fo, env=rad_env,
                           check=True)
        out = subprocess.run(["rtrace", "-h", "-ab", "0", str(oct_)], input=(
            "0 0 1 .5 0 .866\n"), capture_output=True, text=True, env=rad_env).stdout
        irr = subprocess.run(["rtrace", "-h", "-I", "-ab", "0", str(oct_)],
                             input="0 0 0.001 0 0 1\n", capture_output=True, text=True,
                             env=rad_env).stdout
        vals[name] = (float(out.split()[0]), float(irr.split()[0]))
    assert vals["visible"][0] == pytest.approx(1e6) and vals["hidden"][0] == pytest.approx(10)
    assert vals["hidden"][1] == pytest.approx(vals["visible"][1], rel=1e-6)   # the same light
    assert vals["visible"][1] == pytest.approx(1e6 * sunsplat.cap_solid_angle(0.5) * 0.866,
                                               rel=1e-3)


# ---------------------------------------------------------------- through the workflow
@pytest.fixture(scope="module")
def sun_run(tmp_path_factory):
    wd = tmp_path_factory.mktemp("suns")
    cfg = merged(scene="hard/sun_window", calibration={"enabled": False, "samples": 1},
                 validation={"max_rmse": 1e12, "stage_spread": 100.0})
    p = smk(wd, cfg, "all")
    assert p.returncode == 0, p.out[-3000:]
    return wd / "results/hard/sun_window"


def omega_rows(width: int, height: int) -> np.ndarray:
    return sunsplat.cell_solid_angles(width, height // 2)


@pytest.mark.workflow
@pytest.mark.parametrize("stage", list("ABCDEF"))
def test_each_stage_holds_the_suns_flux_in_both_eyes(sun_run, rad_env, stage):
    """(stage - the same stage without the sun) x pixel solid angle, summed over each
    eye, is the sun's light traced over its disc (T x (L_sun - L_sky) x Ω), to RGBE's
    rounding; and that is the glass's transmission times the sun's 1e9 cd/m2 disc."""
    pic = read_hdr(sun_run / f"{stage}.hdr", rad_env) @ LUM
    nosun = read_hdr(sun_run / "nosun" / f"{stage}.hdr", rad_env) @ LUM
    om = omega_rows(W, H)
    samples = json.loads((sun_run / "suns/samples.json").read_text())
    want = sunsplat.samples_flux(samples) @ LUM
    for eye in (0, 1):
        d = (pic - nosun)[eye * 16:(eye + 1) * 16]
        got = float((d * om[:, None]).sum())
        assert got == pytest.approx(want[eye], rel=0.01), (stage, eye)
    sun_lux = 1e9 * sunsplat.cap_solid_angle(0.533)
    assert want[0] == pytest.approx(0.88 * sun_lux, rel=0.02)


@pytest.mark.workflow
@pytest.mark.parametrize("stage", list("ABCDEF"))
def test_vertical_illuminance_of_each_stage_is_rtraces(sun_run, rad_env, stage):
    """The cosine-weighted sum over the hemisphere ahead (+X) of each eye's panorama
    against rtrace -I at the viewpoint facing +X (the sun through the glass dominates)."""
    plan = json.loads((sun_run / "plan.json").read_text())
    if plan["lighting"]["method"] == "photon_map":
        pytest.skip("photon map")
    ev = rtrace_illuminance(sun_run, "2 1.5 1.2 1 0 0", rad_env)
    pic = read_hdr(sun_run / f"{stage}.hdr", rad_env) @ LUM
    for eye, got in enumerate(forward_illuminance(pic)):
        assert got == pytest.approx(ev, rel=0.02), (stage, eye, got, ev)


@pytest.mark.workflow
def test_sun_in_view_is_stable(sun_run, rad_env):
    """No NaN, no negative, no pixel above the sun's luminance, and no pixel of a
    filtered stage darker than without the sun (nothing turns a neighbour black)."""
    for stage in "ABCDEF":
        rgb = read_hdr(sun_run / f"{stage}.hdr", rad_env)
        lum = rgb @ LUM
        assert np.isfinite(rgb).all() and rgb.min() >= 0, stage
        assert lum.max() <= 1e9 * 1.001, stage
        nosun = read_hdr(sun_run / "nosun" / f"{stage}.hdr", rad_env) @ LUM
        assert (lum >= nosun * (1 - 1 / 128)).all(), stage          # RGBE's rounding
    info = hdrio.header_info(sun_run / "A.hdr", rad_env)
    assert info["width"] == W and info["height"] == H


@pytest.mark.workflow
def test_glare_holds_the_sun_at_its_own_size(sun_run, rad_env):
    """Glare by gaze direction looking at the window (+X): evalglare's Ev of the fisheye is
    rtrace -I's at the viewpoint to 2 % in each eye, and the sun is one glare source at
    its direction holding its flux (L_s ω_s cos θ, evalglare's own Eglare, within 3 % of
    the traced samples') in a few of the 128² fisheye's pixels — not spread over the 32²
    panorama's 11° pixel (0.037 sr) as the stage holds it: the fisheye is the stage
    without the sun with the sun's samples added at its own resolution."""
    from radpano import glare
    ev = rtrace_illuminance(sun_run, "2 1.5 1.2 1 0 0", rad_env)
    rows = {(r["eye"], r["azimuth_deg"]): r for r in glare.read_table(sun_run / "glare.csv")}
    doc = json.loads((sun_run / "glare.json").read_text())
    samples = json.loads((sun_run / "suns/samples.json").read_text())
    sun = np.asarray(samples["suns"][0]["direction"], float)
    sun /= np.linalg.norm(sun)
    cos = float(sun @ np.array([1.0, 0.0, 0.0]))
    flux = sunsplat.samples_flux(samples) @ LUM
    pixel = (math.pi / doc["fisheye"]) ** 2
    for i, eye in enumerate(("left", "right")):
        assert rows[(eye, 0.0)]["ev_lx"] == pytest.approx(ev, rel=0.02), eye
        ahead = next(d for d in doc["eyes"][eye] if d["azimuth_deg"] == 0.0)
        near = [s for s in ahead["sources"] if np.degrees(np.arccos(min(1.0, float(
            np.asarray(s["direction"]) @ sun / np.linalg.norm(s["direction"]))))) < 2.0]
        assert len(near) == 1, ahead["sources"]
        assert near[0]["ev_lx"] == pytest.approx(flux[i] * cos, rel=0.03), eye
        assert near[0]["omega_sr"] <= 6 * pixel, (eye, near[0])


@pytest.mark.workflow
def test_a_model_with_an_illum_has_its_sun_conserved(tmp_path):
    """mkillum's `illum` windows stop the light groups (their light is the sky's and the
    sun's together), not the parse: the suns and small lamps are read past them (before,
    every model with an illum failed at the workflow's parse since suns were conserved)."""
    scene = tmp_path / "model"
    scene.mkdir()
    (scene / "scene.rad").write_text(
        "void light solar 0 0 3 1e6 1e6 1e6\nsolar source sun 0 0 4 .5 0 .866 .5\n"
        "void light led 0 0 3 1e4 1e4 1e4\nled sphere bulb 0 0 4 3 0 1.5 0.005\n"
        "void illum window_light 1 void 0 3 5 5 5\n"
        "window_light polygon window 0 0 12 4 -1 1 4 1 1 4 1 2 4 -1 2\n"
        "void plastic grey 0 0 5 .5 .5 .5 0 0\n"
        "grey polygon floor 0 0 12 -5 -5 0 5 -5 0 5 5 0 -5 5 0\n")
    (scene / "scene.yaml").write_text("name: model\ndescription: a sun, a lamp, an illum\n"
                                      "files: [scene.rad]\n"
                                      "viewpoint: [0, 0, 1.5]\n")
    p = smk(tmp_path / "wd", merged(scene=str(scene)), "all", extra=("-n",))
    assert p.returncode == 0, p.out[-2000:]
    assert "sun_samples" in p.out and "sun_stage" in p.out
