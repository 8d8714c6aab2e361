"""Glare by gaze direction (radpano/glare.py, rules/glare.smk): the gaze grid, evalglare's
output read, and the table of the tiny office's shared run (every direction and eye, the
plot, the viewer's JSON)."""
from __future__ import annotations

import csv
import json
import math
import subprocess

import numpy as np
import pytest

from radpano import glare, hdrio


def test_gaze_grid_and_its_errors():
    g = glare.gaze_grid(15, [0, 20])
    assert len(g) == 48 and g[0] == (0.0, 0.0) and g[23] == (345.0, 0.0) and g[24] == (0.0, 20.0)
    assert glare.gaze_grid(360, [0]) == [(0.0, 0.0)]
    for step, els, what in ((7, [0], "divide 360"), (0, [0], "(0, 360]"),
                            (15, [90], "±89")):
        with pytest.raises(glare.GlareError, match=what.replace("(", r"\(").replace(
                "]", r"\]")):
            glare.gaze_grid(step, els)


def test_fisheye_size_follows_the_panorama():
    assert glare.fisheye_size(5760, 800) == 800
    assert glare.fisheye_size(1024, 800) == 512          # the panorama's 180 deg
    assert glare.fisheye_size(32, 800) == 128            # never under 128


def synthetic_fisheye(path, env, n=200):
    """An angular fisheye of 50 cd/m2 with two bright discs (2e5 and 5e4 cd/m2), the
    first right of centre and a little up, the second left and down."""
    y, x = np.mgrid[0:n, 0:n]
    u, v = 2 * (x + 0.5) / n - 1, 1 - 2 * (y + 0.5) / n
    img = np.where(np.hypot(u, v) <= 1, 50 / 179, 0.0)
    img[np.hypot(u - 0.3, v - 0.1) < 0.04] = 2e5 / 179
    img[np.hypot(u + 0.5, v + 0.2) < 0.03] = 5e4 / 179
    hdrio.write_with_pvalue(path, np.repeat(img[:, :, None], 3, axis=2), env,
                            ["VIEW= -vta -vp 0 0 0 -vd 1 0 0 -vu 0 0 1 -vh 180 -vv 180"])


def test_evalglares_output_is_read_whole(tmp_path, rad_env):
    """evalglare -d on a synthetic fisheye: its summary (DGP, Ev ...) and both glare
    sources, their luminance and world directions where the discs are (+X ahead, -Y to
    the right, +Z up)."""
    f = tmp_path / "fish.hdr"
    synthetic_fisheye(f, rad_env)
    out = subprocess.run(["evalglare", "-d", str(f)], capture_output=True, text=True,
                         env=rad_env, check=True).stdout
    res = glare.parse_evalglare(out)
    m = res["metrics"]
    assert {"dgp", "E_v", "dgi", "ugr", "vcp", "E_v_dir", "av_lum"} <= set(m)
    assert 0 < m["dgp"] <= 1 and m["E_v"] > math.pi * 50
    src = sorted(res["sources"], key=lambda s: -s["lum_cd_m2"])
    assert len(src) == 2
    assert src[0]["lum_cd_m2"] == pytest.approx(2e5, rel=0.01)
    assert src[1]["lum_cd_m2"] == pytest.approx(5e4, rel=0.01)
    # the first disc: right of centre (-Y) and up; the second: left (+Y) and down
    assert src[0]["ydir"] < 0 < src[0]["zdir"] and src[1]["ydir"] > 0 > src[1]["zdir"]
    # its solid angle: the disc's (radius 0.04 of the half-width: 3.6 deg)
    assert src[0]["omega_sr"] == pytest.approx(2 * math.pi * (1 - math.cos(
        math.radians(0.04 * 90))), rel=0.1)
    # each source's own illuminance at the eye (Eglare), not the picture's E_v that every
    # line repeats: L omega cos(theta), theta its angle from the view direction (+X)
    for s in src:
        cos = s["xdir"] / math.sqrt(s["xdir"] ** 2 + s["ydir"] ** 2 + s["zdir"] ** 2)
        assert s["ev_lx"] == pytest.approx(s["lum_cd_m2"] * s["omega_sr"] * cos, rel=0.03)
        assert s["picture_ev_lx"] == m["E_v"]
    assert src[0]["ev_lx"] + src[1]["ev_lx"] < m["E_v"]
    # and its world direction's azimuth and elevation in glare_sources.csv's rows: seen
    # from the gaze at azimuth 0, elevation 0
    rows = glare.source_rows([{"azimuth_deg": 0.0, "elevation_deg": 0.0, "eye": "left",
                               "source_list": glare.source_list(src)}])
    assert [r["source"] for r in rows] == [1, 2]
    for r, s in zip(rows, src):
        d = np.array([s["xdir"], s["ydir"], s["zdir"]])
        d /= np.linalg.norm(d)
        assert r["from_gaze_deg"] == pytest.approx(math.degrees(math.acos(d[0])), abs=1e-6)
        assert r["from_gaze_deg"] == pytest.approx(s["from_view_deg"], abs=0.05)
    # right of centre is -Y: an azimuth under 360 (the disc 27 deg off); left (+Y) over 0 (45)
    assert 320 < rows[0]["source_azimuth_deg"] < 340 and 40 < rows[1]["source_azimuth_deg"] < 55
    assert rows[0]["source_elevation_deg"] > 0 > rows[1]["source_elevation_deg"]


def test_evalglare_output_that_is_not_evalglares_is_refused():
    with pytest.raises(glare.GlareError, match="no summary line"):
        glare.parse_evalglare("error reading line 511\n")
    with pytest.raises(glare.GlareError, match="2 names and 1 values"):
        glare.parse_evalglare("dgp,E_v: 0.3\n")
    head = ("2 No pixels x-pos y-pos L_s Omega_s Posindx L_b L_t E_v Edir Max_Lum Sigma "
            "xdir ydir zdir Eglare")
    line = " ".join(["1"] * 17)
    with pytest.raises(glare.GlareError, match="announced 2"):
        glare.parse_evalglare(f"{head}\n{line}\ndgp,E_v: 0.3 100\n")
    with pytest.raises(glare.GlareError, match="has 16 values, its header 17"):
        glare.parse_evalglare(f"{head}\n{line[:-2]}\n{line}\ndgp,E_v: 0.3 100\n")
    with pytest.raises(glare.GlareError, match="lacks ev_lx"):
        glare.parse_evalglare(f"{head[:-7]}\ndgp,E_v: 0.3 100\n")
    assert len(glare.parse_evalglare(f"{head}\n{line}\n{line}\ndgp,E_v: 0.3 100\n")
               ["sources"]) == 2


def test_a_source_without_a_direction_is_refused():
    with pytest.raises(glare.GlareError, match="source 1 of azimuth 30, elevation 0 "
                       r"\(right eye\) has no direction"):
        glare.source_rows([{"azimuth_deg": 30.0, "elevation_deg": 0.0, "eye": "right",
                            "source_list": [{"lum_cd_m2": 1.0, "omega_sr": 1.0,
                                             "direction": [0, 0, 0], "ev_lx": 1.0}]}])


def test_the_table_round_trips(tmp_path):
    rows = [{"azimuth_deg": 15.0, "elevation_deg": 0.0, "eye": "left", "dgp": 0.21,
             "dgi": 3.0, "ugr": 10.5, "vcp": 90.0, "ev_lx": 1234.5, "ev_direct_lx": 100.0,
             "av_lum_cd_m2": 80.0, "sources": 2, "source_lum_cd_m2": 5e3,
             "source_omega_sr": 0.01, "source_list": []}]
    glare.write_table(rows, tmp_path / "glare.csv")
    back = glare.read_table(tmp_path / "glare.csv")
    assert list(back[0]) == glare.COLUMNS
    assert back[0]["eye"] == "left" and back[0]["ev_lx"] == pytest.approx(1234.5)
    doc = glare.viewer_json(rows, "E", 128, 90.0, (1, 2, 3))
    assert doc["eyes"]["left"][0]["dgp"] == 0.21 and doc["forward_deg"] == 90.0


# ---------------------------------------------------------------- the shared tiny run
@pytest.mark.workflow
def test_the_tiny_office_has_glare_for_every_direction_and_eye(tiny_all):
    res = tiny_all / "results/office"
    rows = glare.read_table(res / "glare.csv")
    assert len(rows) == 48                                       # 24 azimuths x 2 eyes
    assert {(r["eye"], r["azimuth_deg"]) for r in rows} == {
        (e, 15.0 * i) for e in ("left", "right") for i in range(24)}
    for r in rows:
        assert 0 <= r["dgp"] <= 1 and r["ev_lx"] > 0, r
    # the office's desk faces +X; looking up at nothing but a lit room, Ev varies, and
    # neither eye's table is a copy of the other's
    left = [r["ev_lx"] for r in rows if r["eye"] == "left"]
    right = [r["ev_lx"] for r in rows if r["eye"] == "right"]
    assert max(left) > 1.2 * min(left) and left != right
    doc = json.loads((res / "glare.json").read_text())
    assert set(doc["eyes"]) == {"left", "right"} and doc["fisheye"] == 128
    assert (res / "glare.png").stat().st_size > 10_000
    # every glare source of glare.json, one row each in glare_sources.csv, and the map
    with open(res / "glare_sources.csv", newline="") as f:
        src = list(csv.DictReader(f))
    assert list(src[0]) == glare.SOURCE_COLUMNS if src else True
    assert len(src) == sum(len(e["sources"]) for eye in doc["eyes"].values() for e in eye)
    assert len(src) == sum(int(r["sources"]) for r in rows) > 0
    for s in src:
        assert 0 <= float(s["source_azimuth_deg"]) < 360 and float(s["omega_sr"]) > 0
        assert float(s["from_gaze_deg"]) <= 90.0          # within the fisheye's 180 deg
    assert (res / "glare_sources.png").stat().st_size > 10_000


# ---------------------------------------------------------------- conserved sources added
def test_fisheye_pixels_cover_the_hemisphere():
    om = glare.fisheye_pixel_solid_angles(64)
    assert om.sum() == pytest.approx(2 * math.pi, rel=2e-4)
    assert om[0, 0] == 0 and om[32, 32] == pytest.approx((math.pi / 64) ** 2, rel=1e-3)


@pytest.mark.parametrize("az, el, sun_az, sun_el", [(0, 0, 20, 10), (90, 0, 170, 5),
                                                     (200, 30, 150, 60), (0, -20, 0, -20)])
def test_conserved_sources_land_in_radiances_own_fisheye_pixels(az, el, sun_az, sun_el,
                                                                rad_env):
    """A sun's samples added to a 64² fisheye: their flux kept exactly (Σ addition x pixel
    solid angle), all of it in the pixels round the sun's direction, which Radiance's own
    vwrays -vta puts within one pixel of it; a sun behind the gaze adds nothing."""
    from test_suns import fake_samples
    n = 64
    sun = glare.direction(sun_az, sun_el)
    samples = fake_samples(sun, [(1e6, 2e6, 3e6), (1e6, 2e6, 3e6)])
    adds = glare.fisheye_additions(samples, "left", az, el, n)
    om = glare.fisheye_pixel_solid_angles(n)
    got = sum(np.asarray(v) * om[r, c] for (r, c), v in adds.items())
    want = np.array([1e6, 2e6, 3e6]) * samples["suns"][0]["omega_sr"] * 400
    np.testing.assert_allclose(got, want, rtol=1e-9)
    assert 1 <= len(adds) <= 4
    # the pixels' centres through vwrays (x from the left, y from the bottom)
    d = glare.direction(az, el)
    view = (f"-vta -vp 0 0 0 -vd {d[0]:.12f} {d[1]:.12f} {d[2]:.12f} -vu 0 0 1 "
            "-vh 180 -vv 180").split()
    pos = "".join(f"{c} {n - 1 - r}\n" for r, c in adds)
    out = subprocess.run(["vwrays", "-i", "-fa", "-x", str(n), "-y", str(n), *view],
                         input=pos, capture_output=True, text=True, env=rad_env,
                         check=True).stdout.split()
    rays = np.array(out, float).reshape(-1, 6)[:, 3:]
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    pixel_deg = 180 / n
    for ray in rays:
        assert math.degrees(math.acos(min(1.0, ray @ np.array(sun)))) < 1.5 * pixel_deg
    behind = glare.fisheye_additions(samples, "left", sun_az + 180, -sun_el, n)
    assert behind == {}


def test_the_right_eyes_samples_are_the_right_eyes():
    from test_suns import fake_samples
    samples = fake_samples(glare.direction(10, 0), [(1.0, 1.0, 1.0), (5.0, 5.0, 5.0)])
    left = glare.fisheye_additions(samples, "left", 0, 0, 64)
    right = glare.fisheye_additions(samples, "right", 0, 0, 64)
    assert left.keys() == right.keys()
    for k in left:
        np.testing.assert_allclose(right[k], 5 * np.asarray(left[k]))


def test_a_direction_in_a_sliver_of_the_rim_keeps_its_light():
    """A direction just inside the 180° circle whose pixel holds too thin a sliver of it
    for the solid angle's 8 x 8 points (pixel (52, 127) of 128²): its light goes to the
    nearest pixel toward the centre that holds some, the flux unchanged."""
    n, phi = 128, 0.1727561800209027
    theta = math.pi / 2 * (1 - 1e-9)
    d, r_, u_ = np.array([1.0, 0, 0]), np.array([0, -1.0, 0]), np.array([0, 0, 1.0])
    w = math.cos(theta) * d + math.sin(theta) * (math.cos(phi) * r_ + math.sin(phi) * u_)
    assert glare.fisheye_pixel_solid_angles(n, np.array(52), np.array(127)) == 0
    samples = {"suns": [{"omega_sr": 1e-4, "eyes": {"left": {
        "directions": [w.tolist()], "difference": [[3.0, 2.0, 1.0]]}}}]}
    adds = glare.fisheye_additions(samples, "left", 0, 0, n)
    assert len(adds) == 1
    (r, c), v = next(iter(adds.items()))
    assert abs(r - 52) <= 2 and abs(c - 127) <= 2 and (r, c) != (52, 127)
    om = glare.fisheye_pixel_solid_angles(n, np.array(r), np.array(c))
    np.testing.assert_allclose(np.asarray(v) * om, [3e-4, 2e-4, 1e-4], rtol=1e-12)
