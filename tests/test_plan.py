"""The simulation plan: each option on exactly when the scene has its effect, with a reason.

Synthetic scenes are written in tmp_path: a 4 x 3 x 3 m room (genbox -i, so xform's inline
commands are exercised) lit by a small light sphere, with one effect added per scene.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import ROOT

from radpano.testbed import build_office
from radpano import enclosure, materials, policy, radscene, plan as pl
from radpano import points as pts

VP = (2.0, 1.5, 1.2)
PAPER = {"dt": 0.05, "dj": 0, "ds": 0.15, "dc": 0.75, "dr": 3, "dp": 512, "st": 0.15,
         "ab": 3, "aa": 0.1, "ar": 512, "ad": 4096, "as": 2048, "lr": 8, "lw": 0.005}

SMALL_LAMP = """
void light bulb
0
0
3 100 100 100

bulb sphere lamp
0
0
4 2 1.5 2.8 0.02
"""


def room(rho: float = 0.7) -> str:
    return f"""
void plastic walls
0
0
5 {rho} {rho} {rho} 0 0

!genbox walls room 4 3 3 -i
"""


def make(tmp_path: Path, body: str, *, rho: float = 0.7, lamp: str = SMALL_LAMP,
         env=None, user=None, base=None, eps: float = 0.05, max_bounces: int = 8,
         photon_map: dict | None = None) -> dict:
    """A plan of a room with one lamp. These tests check the -ab rule and the other
    options, so the photon map is off unless asked for (tests/test_lighting.py has its)."""
    f = tmp_path / "scene.rad"
    f.write_text(room(rho) + lamp + body)
    return pl.build_plan(pl.PlanScene(["scene.rad"], tmp_path, VP),
                         pl.PlanConfig(base=base or PAPER, user=user or {}, target_accuracy=eps,
                                       max_bounces=max_bounces,
                                       photon_map=photon_map or {"use": "off"}), env)


def opt(plan: dict, k: str) -> dict:
    return plan["options"][k]


# --- parsing ----------------------------------------------------------------------------

def test_parse_quotes_comments_alias():
    text = """# a comment 0 0 0
'void' plastic 'red'
0
0
5 .5 .2 .1 0 0   # a comment where a primitive may start
void alias red2 red
red2 polygon "p 1"
0
0
9 0 0 0 1 0 0 0 1 0
"""
    prims = radscene.parse(text)
    assert [(p.type, p.name) for p in prims] == [("plastic", "red"), ("alias", "red2"),
                                                ("polygon", "p 1")]
    a = enclosure.analyse(prims, VP)
    assert a.area == pytest.approx(0.5)
    assert a.rho == pytest.approx(materials.lum((0.5, 0.2, 0.1)))


def test_parse_errors_name_the_place():
    with pytest.raises(radscene.PlanError, match="line 2: expected an argument count"):
        radscene.parse("void plastic x\nzero\n")
    with pytest.raises(radscene.PlanError, match="3 reals announced, 2 found"):
        radscene.parse("void plastic x 0 0 3 1 2")


def test_areas():
    prims = radscene.parse("""void plastic m 0 0 5 .5 .5 .5 0 0
m sphere s 0 0 4 0 0 0 1
m cylinder c 0 0 7 0 0 0 0 0 2 .5
m ring r 0 0 8 0 0 0 0 0 1 .5 1
m cone k 0 0 8 0 0 0 0 0 1 1 0
""")
    a = enclosure.analyse(prims, (5.0, 5.0, 5.0))
    assert a.area == pytest.approx(4 * math.pi + 2 * math.pi * 0.5 * 2
                                   + math.pi * 0.75 + math.pi * math.sqrt(2))


# --- one effect per scene ---------------------------------------------------------------

def test_plain_room_switches_everything_off(tmp_path, rad_env):
    p = make(tmp_path, "", env=rad_env)
    assert (opt(p, "dr")["value"], opt(p, "dr")["source"]) == (0, "off")
    assert "no mirror" in opt(p, "dr")["reason"]
    assert opt(p, "dp")["value"] is None
    assert (opt(p, "ss")["value"], opt(p, "st")["value"]) == (0, 1)
    assert opt(p, "st")["source"] == "off" and "rough specular" in opt(p, "st")["reason"]
    assert (opt(p, "ds")["value"], opt(p, "ds")["source"]) == (0, "off")
    assert "no source subtends" in opt(p, "ds")["reason"]
    ab = opt(p, "ab")["value"]
    assert opt(p, "lr") == {"value": ab, "source": "scene", "reason": opt(p, "lr")["reason"]}
    assert "no specular" in opt(p, "lr")["reason"]
    # not decided by the scene: the base value
    for k in ("dt", "dc", "aa", "ar", "ad", "as"):
        assert opt(p, k) == {"value": PAPER[k], "source": "default",
                             "reason": "base value: the scene does not decide it"}
    # -lw follows -ab (8 here): the paper's .005 would prune the 8th ambient level
    assert ab == 8 and opt(p, "lw")["value"] == pytest.approx(0.5 ** 8 / 10, rel=1e-2)
    assert opt(p, "lw")["value"] <= 0.5 ** 8 / 10 and opt(p, "lw")["source"] == "scene"


def test_mirror_keeps_dr(tmp_path, rad_env):
    p = make(tmp_path, """
void mirror silver
0
0
3 .9 .9 .9
silver polygon glass_wall
0
0
12 3.99 1 1 3.99 2 1 3.99 2 2 3.99 1 2
""", env=rad_env)
    assert opt(p, "dr")["source"] == "scene" and opt(p, "dr")["value"] == 1
    assert "mirror/prism" in opt(p, "dr")["reason"] and "virtual" in opt(p, "dr")["reason"]
    assert opt(p, "dp")["value"] == PAPER["dp"]
    assert opt(p, "lr")["value"] == opt(p, "ab")["value"] + 1
    # a pure mirror needs no specular sampling
    assert opt(p, "st")["value"] == 1 and "traced regardless" in opt(p, "st")["reason"]


def test_two_mirrors_two_relays_bounded_by_base(tmp_path, rad_env):
    body = """
void mirror silver
0
0
3 .9 .9 .9
silver polygon m1
0
0
12 3.99 1 1 3.99 2 1 3.99 2 2 3.99 1 2
silver polygon m2
0
0
12 .01 1 1 .01 1 2 .01 2 2 .01 2 1
silver polygon m3
0
0
12 1 .01 1 2 .01 1 2 .01 2 1 .01 2
"""
    assert opt(make(tmp_path, body, env=rad_env), "dr")["value"] == 3
    assert opt(make(tmp_path, body, env=rad_env, base={**PAPER, "dr": 2}), "dr")["value"] == 2


def test_glass_pane(tmp_path, rad_env):
    p = make(tmp_path, """
void glass pane
0
0
3 .9 .9 .9
pane polygon window
0
0
12 1 .01 1 2 .01 1 2 .01 2 1 .01 2
""", env=rad_env)
    assert opt(p, "dr")["value"] == 0                     # glass makes no virtual sources
    assert opt(p, "st")["source"] == "off"                # pure: no sampling
    assert "pane" in opt(p, "st")["reason"]
    assert opt(p, "lr")["value"] == opt(p, "ab")["value"] + 1
    assert "specular/transmitting" in opt(p, "lr")["reason"]
    assert "transmitting" in p["analysis"]["materials"]["pane"]["effects"]


def test_glossy_metal(tmp_path, rad_env):
    p = make(tmp_path, """
void metal brushed
0
0
5 .8 .8 .8 .9 .05
brushed polygon plate
0
0
12 1 1 .01 2 1 .01 2 2 .01 1 2 .01
""", env=rad_env)
    for k in ("ss", "st"):
        assert opt(p, k)["source"] == "scene" and "brushed" in opt(p, k)["reason"]
    assert (opt(p, "ss")["value"], opt(p, "st")["value"]) == (1.0, PAPER["st"])
    assert opt(p, "dr")["value"] == 0
    assert opt(p, "lr")["value"] == opt(p, "ab")["value"] + 1
    # the same metal polished (roughness 0): pure specular, no sampling
    p0 = make(tmp_path, "void metal polished 0 0 5 .8 .8 .8 .9 0\n"
              "polished polygon plate 0 0 12 1 1 .01 2 1 .01 2 2 .01 1 2 .01\n", env=rad_env)
    assert opt(p0, "st")["source"] == "off" and opt(p0, "lr")["value"] == \
        opt(p0, "ab")["value"] + 1


def test_sun_through_window(tmp_path, rad_env):
    sun = """
void light solar
0
0
3 6e6 6e6 6e6
solar source sun
0
0
4 -.5 .3 -.8 0.533
"""
    p = make(tmp_path, """
void glass pane
0
0
3 .9 .9 .9
pane polygon window
0
0
12 1 .01 1 2 .01 1 2 .01 2 1 .01 2
""", lamp=sun, env=rad_env)
    (s,) = p["analysis"]["sources"]
    assert s["distant"] and s["kind"] == "light"
    assert s["solid_angle_sr"] == pytest.approx(6.8e-5, rel=0.02)    # the sun's 0.533°
    assert opt(p, "ds")["value"] == 0 and opt(p, "ds")["source"] == "off"
    assert opt(p, "lr")["value"] > opt(p, "ab")["value"]
    assert opt(p, "dr")["value"] == 0


def test_sky_needs_one_bounce(tmp_path, rad_env):
    sky = """
void brightfunc skyfunc
2 skybright skybright.cal
0
7 1 1.3 4 .2 .3 .9 .1
skyfunc glow skyglow
0
0
4 1 1 1 0
skyglow source sky
0
0
4 0 0 1 180
"""
    p = make(tmp_path, "", rho=0.01, lamp=sky, env=rad_env, eps=0.5)
    assert p["analysis"]["sky"] and p["analysis"]["sources"][0]["kind"] == "sky (glow)"
    assert opt(p, "ab")["value"] == 1 and "sky" in opt(p, "ab")["reason"]
    assert opt(make(tmp_path, "", rho=0.01, env=rad_env, eps=0.5), "ab")["value"] == 0


def test_large_area_source_keeps_ds(tmp_path, rad_env):
    panel = """
void light panel
0
0
3 50 50 50
panel polygon lum
0
0
12 1.5 1 2.99 1.5 2 2.99 2.5 2 2.99 2.5 1 2.99
"""
    p = make(tmp_path, "", lamp=panel, env=rad_env)
    assert (opt(p, "ds")["value"], opt(p, "ds")["source"]) == (PAPER["ds"], "scene")
    assert "subtend more than 0.15" in opt(p, "ds")["reason"]
    (s,) = p["analysis"]["sources"]
    assert s["area_m2"] == pytest.approx(1.0)
    # seen from 1.79 m straight below-ish: about A cos / d²
    assert s["solid_angle_sr"] == pytest.approx(1.0 * 1.79 / 1.79 / 1.79 ** 2, rel=0.05)


def test_ies_luminaire_is_recognised(tmp_path, rad_env):
    subprocess.run(["ies2rad", "-dm", "-t", "default", "-o", str(tmp_path / "lum"),
                    str(ROOT / "scenes/office/luminaire.ies")], env=rad_env, check=True,
                   capture_output=True)
    lum = subprocess.run(["xform", "-t", "2", "1.5", "2.99", str(tmp_path / "lum.rad")],
                         env=rad_env, check=True, capture_output=True, text=True).stdout
    p = make(tmp_path, "", lamp=lum, env=rad_env)
    (s,) = p["analysis"]["sources"]
    assert s["kind"] == "IES (ies2rad)" and s["area_m2"] == pytest.approx(0.36)


@pytest.mark.parametrize("rho", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_bounces_follow_the_energy_balance(tmp_path, rad_env, rho):
    p = make(tmp_path, "", rho=rho, env=rad_env, eps=0.05, max_bounces=100)
    n = opt(p, "ab")["value"]
    r = p["analysis"]["enclosure"]["rho_diffuse"]
    assert r == pytest.approx(rho, abs=0.01)
    assert r ** (n + 1) <= 0.05 < r ** n              # the least such n
    assert f"{r:.3f}" in opt(p, "ab")["reason"]


def test_white_room_needs_more_bounces_than_dark(tmp_path, rad_env):
    dark = opt(make(tmp_path, "", rho=0.1, env=rad_env), "ab")
    white = opt(make(tmp_path, "", rho=0.9, env=rad_env), "ab")
    assert dark["value"] == 1 and white["value"] == 8
    assert "capped at plan.max_bounces 8" in white["reason"]
    assert "capped" not in dark["reason"]


def test_bounce_rule_values():
    assert policy.bounces(0.5, 0.05, 8) == (4, 0.5 ** 5, False)
    assert policy.bounces(0.0, 0.05, 8)[0] == 0
    assert policy.bounces(0.95, 0.05, 8) == (8, 0.95 ** 9, True)
    assert policy.bounces(0.05, 0.05, 8)[0] == 0          # rho itself within the target


def test_user_settings_win(tmp_path, rad_env):
    user = {"ab": 5, "dr": 4, "st": 0.3, "aa": 0.2, "lr": 2}
    p = make(tmp_path, "", rho=0.1, env=rad_env, user=user)
    for k, v in user.items():
        assert opt(p, k)["value"] == v and opt(p, k)["source"] == "user"
        assert f"config rtrace.{k}" in opt(p, k)["reason"]
    assert "the plan says 0" in opt(p, "dr")["reason"]          # what it would have done
    assert "WARNING: -lr 2 < -ab 5" in opt(p, "lr")["reason"]


def test_off_mode_is_base_plus_user(tmp_path, rad_env):
    (tmp_path / "scene.rad").write_text(room() + SMALL_LAMP)
    p = pl.build_plan(pl.PlanScene(["scene.rad"], tmp_path, VP),
                      pl.PlanConfig(base=PAPER, user={"ab": 1}, mode="off"), rad_env)
    assert {k: o["value"] for k, o in p["options"].items() if k in PAPER} == {**PAPER, "ab": 1}
    p = pl.build_plan(pl.PlanScene(["scene.rad"], tmp_path, VP),
                      pl.PlanConfig(base=PAPER, user={"u": False}, mode="off"), rad_env)
    assert p["options"]["u"] == {"value": False, "source": "user", "reason": "config rtrace.u"}


def test_json_table_and_options(tmp_path, rad_env, capsys):
    p = make(tmp_path, "", env=rad_env)
    out = tmp_path / "res" / "plan.json"
    pl.write_plan(p, out)
    err = capsys.readouterr().err
    # the scene's inline commands first (what a model runs), then the plan
    cmds = p["inline_commands"]
    assert cmds and cmds[0]["command"].startswith("genbox walls room")
    lines = err.splitlines()
    assert lines[0] == f"the scene runs {len(cmds)} inline command(s) (from its folder):"
    assert lines[1] == f"  scene.rad:{cmds[0]['line']}: {cmds[0]['command']}"
    k = 1 + len(cmds)
    assert lines[k + 1].startswith("interreflection: ambient (plan.photon_map.use: off)")
    assert lines[k + 2].split()[:4] == ["option", "value", "source", "reason"]
    assert any(line.startswith("-dr ") and "off" in line for line in err.splitlines())
    args = pl.plan_options(out)
    assert "-dp" not in args and args[args.index("-dr") + 1] == "0"
    i = args.index("-av")
    assert args[i + 1:i + 4] == ["0", "0", "0"]
    assert json.loads(out.read_text())["options"]["ab"]["source"] == "scene"


# --- the office ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def office(tmp_path_factory, rad_env):
    """The office's scene files plus its two ies2rad luminaires, and its octree."""
    d = tmp_path_factory.mktemp("office")
    return d, build_office(d, rad_env)


def test_office_plan(office, rad_env):
    d, sc = office
    p = pl.build_plan(pl.PlanScene(sc["files"], ROOT / "scenes/office", sc["viewpoint"],
                                   extra=[d / "luminaires.rad"]),
                      pl.PlanConfig(base=PAPER, target_accuracy=0.01), rad_env)
    a = p["analysis"]
    assert [s["kind"] for s in a["sources"]] == ["IES (ies2rad)"] * 2
    assert 0.80 < a["enclosure"]["rho_diffuse"] < 0.90
    assert a["virtual_source_surfaces"] == [] and a["rough_specular_materials"] == []
    assert a["materials"]["print1"]["patterns"] == ["print1_pat"]
    o = p["options"]
    assert (o["dr"]["value"], o["st"]["value"], o["ss"]["value"]) == (0, 1, 0)
    assert o["ds"] == {**o["ds"], "value": 0.15, "source": "scene"}
    # the white office needs 27 bounces for 1 %: a photon map, gathered once
    lt = p["lighting"]
    assert lt["method"] == "photon_map" and lt["bounces_needed"] == 27
    per_m2 = policy.PHOTON_MAP_DEFAULTS["photons_per_m2"]
    assert abs(lt["photons"] - per_m2 * a["enclosure"]["area_m2"]) <= per_m2 * 1e-4 + 1
    assert o["ab"]["value"] == 1 and o["lr"]["value"] == 1 and o["ap"]["value"] == "<pmap> 50"


def test_office_switched_off_options_change_nothing(office, rad_env):
    """Cheap check of the benchmark's claim: with the ambient settings equal, the options the
    plan switches off in the office (-dr, -dp, -st, -ss, -lr to -ab) leave the reference
    points' luminances unchanged: with -u- bit for bit (bench/bench_plan.py does the paper's
    quality)."""
    d, sc = office
    cheap = {"u": False, "ab": 1, "aa": 0.2, "ar": 64, "ad": 128, "as": 0}
    p = pl.build_plan(pl.PlanScene(sc["files"], ROOT / "scenes/office", sc["viewpoint"],
                                   extra=[d / "luminaires.rad"]),
                      pl.PlanConfig(base=PAPER, user=cheap), rad_env)
    out = d / "plan.json"
    pl.write_plan(p, out)
    planned = pl.plan_options(out)
    assert planned[:1] == ["-u-"] or "-u-" in planned
    full = ["-u-", *(a for k, v in {**PAPER, **cheap}.items() if k != "u"
                     for a in (f"-{k}", str(v)))]
    plist = pts.load_points(ROOT / "scenes/office/points.csv")
    lp = pts.trace_luminance(d / "office.oct", sc["viewpoint"], plist, planned, rad_env,
                             samples=2, cwd=d)
    lf = pts.trace_luminance(d / "office.oct", sc["viewpoint"], plist, full, rad_env,
                             samples=2, cwd=d)
    assert lp == lf                     # correlated sampling (-u-): the same rays, exactly


@pytest.mark.workflow
def test_plan_rule(tmp_path, rad_env):
    """The workflow's plan rule: user pins win, the table is printed at the start."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump({"plan": {"mode": "auto", "target_accuracy": 0.05,
                                            "max_bounces": 8, "base": PAPER},
                                   "rtrace": {"aa": 0.2}}))
    smk = str(Path(sys.executable).parent / "snakemake")
    r = subprocess.run([smk, "results/office/plan.json", "-s", str(ROOT / "Snakefile"), "-d",
                        str(tmp_path / "run"), "--cores", "1", "--configfile", str(cfg)],
                       capture_output=True, text=True)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    p = json.loads((tmp_path / "run/results/office/plan.json").read_text())
    assert p["options"]["aa"] == {**p["options"]["aa"], "value": 0.2, "source": "user"}
    assert p["options"]["dr"]["source"] == "off"
    log = (tmp_path / "run/results/office/logs/plan.log").read_text()
    assert "option" in log and "-ab" in log
    assert "-ab" in r.stderr            # the table is printed at the start of the run


def test_mixture_inherits_effects(tmp_path, rad_env):
    p = make(tmp_path, """
void mirror silver 0 0 3 .9 .9 .9
void plastic paint 0 0 5 .5 .5 .5 0 0
void mixfunc worn 4 silver paint .5 . 0 0
worn polygon panel 0 0 12 3.99 1 1 3.99 2 1 3.99 2 2 3.99 1 2
""", env=rad_env)
    assert opt(p, "dr")["source"] == "scene"
    assert p["analysis"]["materials"]["worn"]["note"] == "mixture of silver and paint"


def test_trans_diffuse_only_is_not_specular(tmp_path, rad_env):
    diffuse = make(tmp_path, "void trans shade 0 0 7 .8 .8 .8 0 0 .5 0\n"
                   "shade polygon blind 0 0 12 1 .01 1 2 .01 1 2 .01 2 1 .01 2\n", env=rad_env)
    assert opt(diffuse, "st")["source"] == "off"
    assert opt(diffuse, "lr")["value"] == opt(diffuse, "ab")["value"]
    frosted = make(tmp_path, "void trans frost 0 0 7 .8 .8 .8 0 .1 .6 .8\n"
                   "frost polygon pane 0 0 12 1 .01 1 2 .01 1 2 .01 2 1 .01 2\n", env=rad_env)
    assert opt(frosted, "ss")["source"] == "scene" and "frost" in opt(frosted, "ss")["reason"]


def test_xform_failure_is_one_message(tmp_path, rad_env):
    with pytest.raises(radscene.PlanError, match="xform .*nosuch.rad"):
        pl.build_plan(pl.PlanScene(["nosuch.rad"], tmp_path, VP), pl.PlanConfig(), rad_env)


def test_options_cli(tmp_path, rad_env):
    out = tmp_path / "plan.json"
    pl.write_plan(make(tmp_path, "", env=rad_env), out)
    r = subprocess.run([sys.executable, str(ROOT / "bin/plan.py"), "options", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.split() == pl.plan_options(out)
    r = subprocess.run([sys.executable, str(ROOT / "bin/plan.py"), "options",
                        str(tmp_path / "none.json")], capture_output=True, text=True)
    assert r.returncode == 1 and r.stderr.startswith("plan: ")
