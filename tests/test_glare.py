"""Glare by gaze direction (radpano/glare.py, rules/glare.smk): the gaze grid, evalglare's
output read, and the table of the tiny office's shared run (every direction and eye, the
plot, the viewer's JSON)."""
from __future__ import annotations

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


def test_evalglare_output_that_is_not_evalglares_is_refused():
    with pytest.raises(glare.GlareError, match="no summary line"):
        glare.parse_evalglare("error reading line 511\n")
    with pytest.raises(glare.GlareError, match="2 names and 1 values"):
        glare.parse_evalglare("dgp,E_v: 0.3\n")
    with pytest.raises(glare.GlareError, match="announced 2"):
        glare.parse_evalglare("2 No pixels x-pos\n1 2 3\ndgp,E_v: 0.3 100\n")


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
