"""The plan reads the space round the viewpoint (issue 28): ambient resolution from the
region the viewpoint sees, not a whole exterior ZONE; electric `illum` sources are not
daylight; an exterior view is not "a sky through windows"; a viewpoint far from every
surface is warned of."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from radpano import guards
from radpano import plan as pl

ROOM = """void plastic wall
0
0
5 .6 .6 .6 0 0
!genbox wall room 4 3 3 -i
void light lamp
0
0
3 10 10 10
lamp sphere bulb
0
0
4 2 1.5 2.8 0.05
"""
# a ground plane of a city block round the room: the scene is 1746 m across
GROUND = """void plastic asphalt
0
0
5 .1 .1 .1 0 0
asphalt polygon ground
0
0
12 -873 -873 -0.01  873 -873 -0.01  873 873 -0.01  -873 873 -0.01
"""
SKY = """!gensky 3 21 12 -a 45 -o 0 -m 0 +s
skyfunc glow sky_glow
0
0
4 1 1 1 0
sky_glow source sky
0
0
4 0 0 1 180
"""
ILLUM = """void illum lamp_out
0
0
3 5 5 5
lamp_out polygon diffuser
0
0
12 1.5 1 2.99  2.5 1 2.99  2.5 2 2.99  1.5 2 2.99
"""


def planned(tmp_path: Path, text: str, vp, env, model=None) -> dict:
    (tmp_path / "s.rad").write_text(text)
    oct_ = tmp_path / "s.oct"
    with open(oct_, "wb") as fo:
        subprocess.run(["oconv", "-f", "s.rad"], cwd=tmp_path, env=env, stdout=fo, check=True)
    return pl.build_plan(pl.PlanScene(["s.rad"], tmp_path, vp, model=model or {}, octree=oct_),
                         pl.PlanConfig(), env)


def test_ambient_resolution_from_what_the_viewpoint_sees(tmp_path, rad_env):
    """A 4 x 3 x 3 m room on a 1746 m ground in an exterior ZONE of the whole block, DETAIL
    Medium: rad's -ar from the zone would be 16 (ambient values 109 m apart); the region
    the viewpoint sees is the room (mean size 3.3 m), so -ar = 16 x 1746 / 3.3."""
    zone = {"kind": "exterior", "box": [-873, 873, -873, 873, 0, 1746]}
    model = {"name": "m.rif", "quality": {"DETAIL": "MEDIUM"}, "zone": zone}
    p = planned(tmp_path, ROOM + GROUND, (2, 1.5, 1.5), rad_env, model)
    view = p["analysis"]["view"]
    assert view["hit_fraction"] == 1.0 and view["nearest_m"] == pytest.approx(1.5, abs=0.01)
    assert view["mean_size_m"] == pytest.approx(10 / 3, rel=0.05)
    ar = p["options"]["ar"]
    assert ar["value"] == pytest.approx(16 * 1746 / view["mean_size_m"], rel=0.01)
    assert "region the viewpoint sees" in ar["reason"]
    # without the probe (no octree) it is rad's: the zone's size
    (tmp_path / "s.rad").write_text(ROOM + GROUND)
    rad = pl.build_plan(pl.PlanScene(["s.rad"], tmp_path, (2, 1.5, 1.5), model=model),
                        pl.PlanConfig(), rad_env)
    assert rad["options"]["ar"]["value"] == 16 and rad["analysis"]["view"] is None


def test_electric_illum_is_not_daylight(tmp_path, rad_env):
    p = planned(tmp_path, ROOM + ILLUM, (2, 1.5, 1.5), rad_env)
    assert "daylight" not in p
    assert any("diffuser" in n and "electric light" in n for n in p["analysis"]["notes"]), \
        p["analysis"]["notes"]


def test_an_exterior_view_is_lit_by_the_sky_itself(tmp_path, rad_env):
    """On the ground under the sky, a pane of glass nearby: not 'a sky lights the interior
    through windows' (and no -ad raised for it)."""
    glass = ("void glass pane\n0\n0\n3 .9 .9 .9\n"
             "pane polygon window\n0\n0\n12 3 -1 0  3 1 0  3 1 2  3 -1 2\n")
    p = planned(tmp_path, SKY + GROUND + glass, (0, 0, 1.6), rad_env)
    reasons = " ".join(p["daylight"]["reasons"])
    assert "sees the sky directly" in reasons and "through 1 window" not in reasons
    assert "window" not in p["options"]["ad"]["reason"]


def test_a_viewpoint_far_from_everything_is_warned_of(tmp_path, rad_env):
    (tmp_path / "s.rad").write_text(ROOM)
    oct_ = tmp_path / "s.oct"
    with open(oct_, "wb") as fo:
        subprocess.run(["oconv", "-f", "s.rad"], cwd=tmp_path, env=rad_env, stdout=fo,
                       check=True)
    plan = pl.build_plan(pl.PlanScene(["s.rad"], tmp_path, (2, 1.5, 1.5)), pl.PlanConfig(),
                         rad_env)
    opts: list[str] = []
    far = guards.check_scene(str(oct_), (150, 1.5, 1.5), plan, None, opts, rad_env)
    assert any("from the nearest surface" in w or "sees no surface" in w
               for w in far["warnings"]), far
    near = guards.check_scene(str(oct_), (2, 1.5, 1.5), plan, None, opts, rad_env)
    assert not any("nearest surface" in w for w in near["warnings"])
