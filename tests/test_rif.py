"""Any Radiance model: scenes from anywhere, .rif import (radpano/rif.py), the forward
direction on both ray paths, the plan's media and daylight rows, inline commands listed,
the guard rails (radpano/guards.py). The models are tests/data/rif/: a box room with a
mist region and two spotlights, a daylit room (window, gensky, sun), a courtyard
(ZONE=E, illum=)."""
from __future__ import annotations

import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run, tool
from radpano import guards, hdrio, points, radscene, rif
from radpano import plan as pl
from radpano import raycmd
from radpano.forward import ForwardError, follow_forward, forward_azimuth, parse_forward
from radpano.scene import SceneError, load_scene, resolve_scene

DATA = ROOT / "tests" / "data" / "rif"
MIST, DAY, YARD = (DATA / n / "model.rif" for n in ("mist_room", "daylit_room", "courtyard"))


def write(d: Path, name: str, text: str) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_text(text)
    return d / name


# --- the import --------------------------------------------------------------------------

def test_files_in_rads_order_view_zone_and_pinned_options():
    r = rif.load_rif(MIST)
    # materials, then every scene= line in order (two lines here), then illum
    assert r.files == ["materials.rad", "room.rad", "lights.rad", "fog.rad"]
    assert (r.view_name, r.viewpoint, r.forward) == ("front", [0.5, 1.5, 1.5], [1.0, 0.0, 0.0])
    assert r.zone == {"kind": "interior", "box": [0, 4, 0, 3, 0, 3]}
    assert r.render == {"aa": 0.2}                     # -ps 4 is rpict's: noted, not pinned
    assert r.quality == {"QUALITY": "MEDIUM", "INDIRECT": 1, "VARIABILITY": "LOW",
                         "DETAIL": "MEDIUM", "PENUMBRAS": False}
    notes = " | ".join(r.notes)
    for word in ("-vh 60", "-vv 45", "-ps 4", "OCTREE=", "EXPOSURE="):
        assert word in notes
    side = rif.load_rif(MIST, "side")
    assert (side.viewpoint, side.forward) == ([2.0, 0.4, 1.5], [0.0, 1.0, 0.0])
    with pytest.raises(rif.RifError, match="no view named 'top'.*front, side"):
        rif.load_rif(MIST, "top")


def test_exterior_zone_illum_last_and_a_standard_view():
    r = rif.load_rif(YARD)
    assert r.files[-1] == "window.rad" and r.illum == ["window.rad"]
    assert r.zone["kind"] == "exterior"
    assert r.render == {"ab": 2, "u": True, "me": "0 0 0"}
    assert any("mkillum is not run" in n for n in r.notes)
    # rad's standard view X of an exterior zone: 2 zone sizes out on +X, looking back
    x = rif.load_rif(YARD, "X")
    assert x.viewpoint == [20.0, 0.0, 2.0] and x.forward == [-10.0, -0.0, -0.0]


def test_unknown_variables_are_named_and_abbreviations_work(tmp_path):
    write(tmp_path, "a.rad", "void plastic p 0 0 5 .5 .5 .5 0 0\n")
    bad = write(tmp_path, "bad.rif", "scene= a.rad\nQUALTY= H\nfoo = bar\nview= -vp 0 0 1\n")
    with pytest.raises(rif.RifError, match=r"unknown variable\(s\) 'QUALTY' \(line 2\), "
                                           r"'foo' \(line 3\)"):
        rif.load_rif(bad)
    ok = write(tmp_path, "ok.rif", "sce= a.rad\nQUA= High\nIND= 2\nPEN= true\n"
                                   "vi= -vp 0 0 1 -vd 0 1 0\n")
    r = rif.load_rif(ok)
    assert r.quality == {"QUALITY": "HIGH", "INDIRECT": 2, "PENUMBRAS": True}
    for text, match in [("scene= a.rad\nUP= W\nview= -vp 0 0 1\n", "UP must name an axis"),
                        ("scene= a.rad\nZONE= I 0 1 0 1\n", "ZONE must be"),
                        ("scene= a.rad\nview= -vp 0 0 1\nrender= -zz 3\n", "-zz"),
                        ("scene= missing.rad\n", "missing.rad"),
                        ("scene= a.rad\nview= X\n", "line 2: standard view .X.*none"),
                        ("scene= a.rad\n", "no view=, so rad.s default view .X."),
                        ("scene= a.rad\nview= -vd 1 0 0\n", "no -vp"),
                        ("scene= a.rad\nQUALITY= best\n", "LOW, MEDIUM or HIGH")]:
        with pytest.raises(rif.RifError, match=match):
            rif.load_rif(write(tmp_path, "x.rif", text))


INC, TILT, VFILES, PLAN, ROPTS = (DATA / n / "model.rif" for n in (
    "includes", "tilted_views", "view_files", "plan_views", "render_options"))


def test_at_includes_in_render_and_view_options(tmp_path):
    """@file words are spliced in where they stand (nested ones too, every name relative
    to the .rif's folder); later options override earlier ones."""
    r = rif.load_rif(INC)
    # -ab 2, the include's -aa -ar -ad, its nested -as -me, its -lw 5e-3, then -lw 1e-3;
    # the second render= line's include sets -ab 3
    assert r.render == {"ab": 3, "aa": 0.1, "ar": 64, "ad": 512, "as": 128,
                        "me": "0.01 0.02 0.03", "lw": 0.001}
    assert (r.viewpoint, r.forward) == ([2.0, 1.0, 1.5], [0.0, 1.0, 0.0])   # -vf, then @
    v2 = rif.load_rif(INC, "v2")
    assert (v2.viewpoint, v2.forward) == ([1.0, 1.0, 1.5], [0.0, 1.0, 0.0])
    assert any("-vh 50" in n for n in v2.notes)
    # a missing include: the .rif's line and the include's name
    shutil.copytree(INC.parent, tmp_path / "m")
    model = tmp_path / "m" / "model.rif"
    (tmp_path / "m" / "opts" / "nested.opt").unlink()
    with pytest.raises(rif.RifError, match=r"model.rif: line 6: '@opts/common.opt' line 5: "
                                           r"include file '@opts/nested.opt' does not exist"):
        rif.load_rif(model)
    write(tmp_path / "m" / "opts", "nested.opt", "-as 128\n@opts/common.opt\n")   # a cycle
    with pytest.raises(rif.RifError, match="nested more than 8 deep"):
        rif.load_rif(model)
    write(tmp_path / "m" / "opts", "nested.opt", "-as 'x\n")
    with pytest.raises(rif.RifError, match=r"'@opts/nested.opt' line 1: No closing quotation"):
        rif.load_rif(model)
    write(tmp_path / "m" / "opts", "nested.opt", "-as 12 -zz 3\n")
    with pytest.raises(rif.RifError, match=r"line 6: '@opts/common.opt' line 5: "
                                           r"'@opts/nested.opt' line 1: render=: option '-zz'"):
        rif.load_rif(model)
    model.write_text(model.read_text().replace("@views/more.vopt", "@views/gone.vopt"))
    with pytest.raises(rif.RifError, match=r"line 4: include file '@views/gone.vopt'"):
        rif.load_rif(model)


def test_views_are_levelled_with_a_note():
    """A VR panorama is level: tilted, sideways and upside-down up vectors and a -vd that
    looks up or down give -vd's horizontal part, said so; a vertical -vd faces +X."""
    cases = {"tilted": [0.0, 1.0, 0.0], "down": [1.0, 1.0, 0.0], "upside": [-1.0, 0.0, 0.0],
             "sideways": [0.0, -1.0, 0.0], "floor": [1.0, 0.0, 0.0],
             "camera": [-0.8, -0.5, 0.0]}
    for name, forward in cases.items():
        r = rif.load_rif(TILT, name)
        assert r.forward == forward, name
        assert r.viewpoint == {"floor": [2.0, 1.5, 2.5], "camera": [3.0, 2.0, 1.6]}.get(
            name, [1.0, 1.0, 1.5])
    notes = {name: " | ".join(rif.load_rif(TILT, name).notes) for name in cases}
    assert "levelled" in notes["tilted"] and "-vu 0.07 0 1 -vd 0 1 0" in notes["tilted"]
    assert "-vu 0 0 1 -vd 1 1 -0.4" in notes["down"]
    assert "-vu 0 0 -1" in notes["upside"] and "-vu 1 0 0" in notes["sideways"]
    assert "-vd 0 0 -1 is vertical: the panorama faces +X" in notes["floor"]
    assert "-vu 0.05 0.03 1 -vd -0.8 -0.5 -0.1" in notes["camera"]   # from its -vf file


def test_view_errors_cite_the_view_file_line(tmp_path):
    write(tmp_path, "a.rad", "void plastic p 0 0 5 .5 .5 .5 0 0\n")
    write(tmp_path, "cam.vf", "# a camera\nrvu -vtv -vp 1 1 1 -vd 1 0 0\n"
                              "VIEW= -vu 0 0 0\n")
    m = write(tmp_path, "m.rif", "scene= a.rad\n\nview= c -vf cam.vf\n")
    with pytest.raises(rif.RifError, match=r"m.rif: line 3: view file 'cam.vf' line 3: "
                                           r"-vu 0 0 0: a direction cannot be zero"):
        rif.load_rif(m)
    write(tmp_path, "cam.vf", "rpict -vp 1 x 1 -vd 1 0 0\n")
    with pytest.raises(rif.RifError, match=r"view file 'cam.vf' line 1: -vp 1 x 1"):
        rif.load_rif(m)
    write(tmp_path, "cam.vf", "rvu -vtq -vp 1 1 1\n")
    with pytest.raises(rif.RifError, match=r"view file 'cam.vf' line 1: view type '-vtq'"):
        rif.load_rif(m)
    write(tmp_path, "cam.vf", "rvu -vp 1 1 1 -vf cam.vf\n")                   # a cycle
    with pytest.raises(rif.RifError, match=r"cam.vf' line 1: -vf cam.vf: view files nested"):
        rif.load_rif(m)
    for text, match in [("view= c -vf nowhere.vf\n", r"line 2: view file 'nowhere.vf' does "
                                                     r"not exist"),
                        ("view= c -vp 1 1 1 -vf\n", r"line 2: -vf needs a view file name"),
                        ("view= c -vp 1 1 1 -vq 3\n", r"line 2: view option '-vq' unknown")]:
        with pytest.raises(rif.RifError, match=match):
            rif.load_rif(write(tmp_path, "x.rif", "scene= a.rad\n" + text))


def test_view_files_and_picture_headers_in_order():
    """-vf reads rvu/rpict view lines and a picture's header (VIEW= lines, up to the empty
    line, latin-1, never its pixels); the options after -vf override the file's and the
    file's override those before it."""
    got = {v: (r.viewpoint, r.forward) for v in ("pic", "after", "before", "rpict", "nested")
           for r in [rif.load_rif(VFILES, v)]}
    assert got == {"pic": ([1.5, 2.0, 1.5], [0.0, 1.0, 0.0]),
                   "after": ([1.5, 2.0, 1.5], [1.0, 1.0, 0.0]),
                   "before": ([1.5, 2.0, 1.5], [0.0, 1.0, 0.0]),
                   "rpict": ([2.5, 1.0, 1.5], [1.0, 0.0, 0.0]),
                   "nested": ([0.5, 0.5, 1.0], [0.0, -1.0, 0.0])}
    assert any("-vh 60" in n for n in rif.load_rif(VFILES, "pic").notes)


def test_a_model_with_another_up_axis_is_turned_z_up(tmp_path, rad_env):
    """UP=Y (and X, -Y, -Z): every scene file goes to oconv through `!xform <rotation>`,
    a scene= command through `| xform <rotation>`, the views and the ZONE turned alike,
    then the view is levelled: a Y-up model's viewpoint, looking along its horizon (-vu
    0 1 0), faces the same thing once turned. Checked by tracing: from the turned
    viewpoint along the turned forward, the ray meets the red wall it met in the model."""
    write(tmp_path, "a.rad", "void plastic red 0 0 5 .9 .1 .1 0 0\n"
                             "red polygon wall 0 0 12  5 -1 -1  5 1 -1  5 1 1  5 -1 1\n")
    for up, turn in [("Y", "-rx 90"), ("+X", "-ry -90"), ("-Y", "-rx -90"), ("-Z", "-rx 180")]:
        # in the model's own axes: the viewpoint at the origin, looking at the wall (+X)
        # along the horizon, up the model's UP axis
        axis = {"Y": "0 1 0", "+X": "1 0 0", "-Y": "0 -1 0", "-Z": "0 0 -1"}[up]
        look = "1 0 0" if "X" not in up else "0 1 0"
        m = write(tmp_path, "m.rif", f"scene= a.rad '!echo void plastic g 0 0 5 .5 .5 .5 0 0'"
                                     f"\nUP= {up}\nZONE= I -1 6 -2 2 -2 2\n"
                                     f"view= -vp 0 0 0 -vd {look} -vu {axis}\n")
        r = rif.load_rif(m)
        assert r.turn == turn and r.inputs == ["a.rad"]
        assert r.files == [f"!xform {turn} a.rad",
                           f"!echo void plastic g 0 0 5 .5 .5 .5 0 0 | xform {turn}"]
        assert any("turned Z up" in n for n in r.notes) and not any(
            "levelled" in n for n in r.notes), r.notes
        assert r.forward[2] == pytest.approx(0, abs=1e-12)
        box = r.zone["box"]
        assert all(box[2 * k] < box[2 * k + 1] for k in range(3))
        oct_ = tmp_path / "m.oct"
        with open(oct_, "wb") as fo:
            subprocess.run(["oconv", "-f", *r.files], cwd=tmp_path, env=rad_env, stdout=fo,
                           check=True)
        ray = " ".join(map(str, [*r.viewpoint, *r.forward])) + "\n"
        if "X" in up:                              # the wall is along the model's X = up
            continue
        out = subprocess.run(["rtrace", "-h", "-oL", str(oct_)], input=ray, env=rad_env,
                             capture_output=True, text=True, check=True).stdout
        assert float(out.split()[0]) == pytest.approx(5, rel=1e-6), (up, r.forward, out)
    for up in ("Z", "+Z", "z"):
        r = rif.load_rif(write(tmp_path, "m.rif", f"scene= a.rad\nUP= {up}\nview= -vp 0 0 1\n"))
        assert r.turn == "" and r.files == ["a.rad"]


def test_rtraces_whole_option_set_in_render():
    r = rif.load_rif(ROPTS)
    assert r.render == {
        "dt": 0.05, "dc": 0.5, "dj": 0.7, "ds": 0.15, "dr": 3, "dp": 256, "dv": False,
        "ss": 2, "st": 0.1, "bv": False, "av": ".01 .01 .01", "aw": 2, "ab": 2, "aa": 0.15,
        "ar": 128, "ad": 2048, "as": 1024, "ai": "lamp", "am": 0.5, "me": ".01 .01 .01",
        "ma": ".8 .8 .8", "mg": 0.2, "ms": 0.3, "lr": -8, "lw": 1e-4, "i": False,
        "I": True, "u": True}            # -u0, then a bare -u toggles it back on
    notes = " | ".join(r.notes)
    for word in ("-ld+", "-n 4", "-e errors.txt", "-w-", "-w ignored", "-h-", "-t 30",
                 "-x 512", "-y 256", "-faf", "-fdc", "-ov", "-odv", "-ap caustic.gpm 50",
                 "-ap global.gpm ignored", "-ac 4", "-aC 1M", "-af old.amb", "-co+",
                 "-cs 12", "-cw 380 780", "-pc .64 .33 .3 .6 .15 .06 .3333 .3333", "-pRGB",
                 "-pXYZ", "-pY", "-ps 4", "-pt .08", "-pj .6", "-pa 1", "-pm 0", "-pd 0",
                 "-vtv", "-vh 45", "-vf other.vf", "-o pic.hdr", "-bv: a bare switch"):
        assert word in notes, word
    assert "-ap" not in r.render and "n" not in r.render


@pytest.mark.parametrize("opts, match", [
    ("-zz 3", "line 3: render=: option '-zz'"), ("-ab", "-ab needs 1 value"),
    ("-pc 1 2 3", "-pc needs 8 value"), ("-aa x", "-aa x"), ("-fx", "option '-fx'"),
    ("-pQ", "option '-pQ'"), ("-e 'x=1'", "expressions in render= are not supported"),
    ("-f funcs.cal", "function files"), ("-ld2", "option '-ld2'")])
def test_render_errors_name_the_option_and_its_line(tmp_path, opts, match):
    write(tmp_path, "a.rad", "void plastic p 0 0 5 .5 .5 .5 0 0\n")
    m = write(tmp_path, "m.rif", f"scene= a.rad\nrender= -ab 1\nrender= {opts}\n"
                                 "view= -vp 0 0 1\n")
    with pytest.raises(rif.RifError, match=match):
        rif.load_rif(m)


def test_standard_views_as_rad_places_them():
    """x/X y/Y z/Z (each at most once, in that order) then an optional view type, from
    the zone's centre; a plan view along Z alone is vertical: it faces +X, said so."""
    zone = {"kind": "interior", "box": [0, 4, 0, 2, 0, 3]}
    assert rif.standard_view("xZl", zone, PLAN, 1) == ([2 - 0.45 * 4, 1, 1.5 + 0.45 * 3],
                                                       [4, 0, -3])
    assert rif.standard_view("yx", zone, PLAN, 1) is None          # not in x, y, z order
    assert rif.standard_view("XX", zone, PLAN, 1) is None
    assert rif.standard_view("v", zone, PLAN, 1) is None
    out = rif.standard_view("X", {**zone, "kind": "exterior"}, PLAN, 1)
    assert out == ([2 + 2 * 4, 1, 1.5], [-4, 0, 0])
    r = rif.load_rif(PLAN, "xZl")
    assert r.viewpoint == pytest.approx([0.2, 1.0, 2.85]) and r.forward == [4.0, 0.0, 0.0]
    assert any("-vtl ignored" in n for n in r.notes)
    assert any("levelled" in n and "-vd 4 0 -3" in n for n in r.notes)
    z = rif.load_rif(PLAN, "Z")
    assert z.viewpoint == pytest.approx([2.0, 1.0, 2.85]) and z.forward == [1.0, 0.0, 0.0]
    assert any("-vd 0 0 -3 is vertical: the panorama faces +X" in n for n in z.notes)
    xy = rif.load_rif(PLAN, "Xy")
    assert xy.viewpoint == pytest.approx([3.8, 0.1, 1.5]) and xy.forward == [-4.0, 2.0, 0.0]
    with pytest.raises(rif.RifError, match="line 7: view 'yx' has no -vp"):
        rif.load_rif(PLAN, "yx")


def test_a_scene_from_anywhere(tmp_path):
    assert resolve_scene("office", ROOT)[0] == "bundled"
    # a scene folder and its scene.yaml, given relative to the working directory
    folder = tmp_path / "elsewhere" / "room"
    shutil.copytree(ROOT / "scenes" / "hard" / "black_room", folder)
    (folder / "scene.yaml").write_text((folder / "scene.yaml").read_text().replace(
        "name: hard/black_room", "name: my_room").replace("points: points.csv\n", ""))
    for spec in ("elsewhere/room", "elsewhere/room/scene.yaml", str(folder)):
        sc = load_scene(spec, ROOT, tmp_path)
        assert (sc.name, sc.dir, sc.points) == ("my_room", str(folder), None)
    sc = load_scene(os.path.relpath(MIST, tmp_path), ROOT, tmp_path)
    assert sc.name == "model" and sc.dir == str(MIST.parent) and sc.rif.render
    assert sc.paths == [str(MIST.parent / f) for f in sc.files]
    with pytest.raises(SceneError, match="neither a bundled scene.*office"):
        load_scene("nowhere/at/all", ROOT, tmp_path)
    (folder / "scene.yaml").write_text((folder / "scene.yaml").read_text().replace(
        "name: my_room", "name: ../up"))
    with pytest.raises(SceneError, match="cannot name a results/ folder"):
        load_scene(str(folder), ROOT)


def test_forward_direction_parsing_and_study_areas():
    assert parse_forward(None, "x") is None
    assert np.allclose(parse_forward(90, "x"), [0, 1, 0])
    assert forward_azimuth([0, -1, -0.2]) == pytest.approx(-90)
    assert forward_azimuth(None) == 0.0
    with pytest.raises(ForwardError, match="no horizontal part"):
        parse_forward([0, 0, 1], "x")
    areas = {"a": [0.1, 0.2, 0.2, 0.3], "b": [0.9, 0.2, 0.98, 0.3]}
    assert follow_forward(areas, 0) == areas
    moved = follow_forward(areas, 90)       # things move a quarter width right
    assert moved["a"] == pytest.approx([0.35, 0.2, 0.45, 0.3])
    assert moved["b"] == pytest.approx([0.15, 0.2, 0.23, 0.3])    # wrapped at the seam


# --- the forward direction on both ray paths ------------------------------------------------

@pytest.fixture(scope="module")
def cal_env(rad_env):
    env = dict(rad_env)
    env["RAYPATH"] = os.pathsep.join([env["RAYPATH"], str(ROOT / "cal")])
    return env


def test_eqrays_compat_az_gives_the_cal_paths_rays_exactly(cal_env):
    view = {"ipd": 0.06, "ex": 0.01, "ez": 0.02}
    for jitter in (0.0, 1.2):
        cal, _ = raycmd.ray_command("cal", "", 16, 8, 0, 8, jitter, [1, 2, 1.2], view, 1, -37.5)
        ref = run(cal, shell=True, env=cal_env).stdout
        eq = [tool("eqrays"), "-x", "16", "-y", "8", "-vp", "1", "2", "1.2", "-az", "-37.5",
              "-ipd", "0.06", "-ex", "0.01", "-ez", "0.02", "-compat", "-fa",
              *(["-j", "1.2"] if jitter else [])]
        assert run(eq, env=cal_env).stdout == ref
    # +X: the commands are the ones the office has always run
    cmd, _ = raycmd.ray_command("eqrays", "T", 8, 4, 0, 4, 0.0, [0, 0, 0], view, 1, 0.0)
    assert "-az" not in cmd
    assert "AZ0" not in raycmd.ray_command("cal", "T", 8, 4, 0, 4, 0.0, [0, 0, 0], view, 1, 0.0)[0]
    p = run([tool("eqrays"), "-x", "8", "-y", "4", "-az", "400"], env=cal_env, check=False)
    assert p.returncode == 2 and b"-az: '400' is out of range" in p.stderr


@pytest.mark.parametrize("raygen", ["eqrays", "cal"])
def test_a_marker_at_the_forward_azimuth_lands_in_the_centre_column(tmp_path, cal_env,
                                                                    raygen):
    """A small glowing ball 5 m away at azimuth -63.5 deg in a black world: with forward
    -63.5 deg it is brightest in the centre column (16 of 33) of both eyes."""
    az = -63.5
    a = math.radians(az)
    c = (5 * math.cos(a), 5 * math.sin(a), 0.0)
    (tmp_path / "m.rad").write_text(
        "void glow marker 0 0 4 100 100 100 0\n"
        f"marker sphere ball 0 0 4 {c[0]:.6f} {c[1]:.6f} {c[2]:.6f} 0.3\n")
    octree = tmp_path / "m.oct"
    octree.write_bytes(run(["oconv", str(tmp_path / "m.rad")], env=cal_env).stdout)
    w, h = 33, 18                   # 9 rows an eye: the middle one at altitude 0
    cmd, fmt = raycmd.ray_command(raygen, str(Path(tool("eqrays")).parent), w, h, 0, h, 0.0,
                              [0, 0, 0], {"ipd": 0.06, "ex": 0, "ez": 0}, 1, az)
    pic = tmp_path / "p.hdr"
    run(f"{cmd} | rtrace -f{fmt}c -x {w} -y {h} -ab 0 {octree} > {pic}", shell=True,
        env=cal_env)
    lum = hdrio.read_with_pvalue(pic, cal_env) @ hdrio.LUM_WEIGHTS
    for eye in (lum[:h // 2], lum[h // 2:]):
        assert eye.max() > 0
        assert int(np.unravel_index(eye.argmax(), eye.shape)[1]) == w // 2
    # and the validation's projection finds it there too
    for eye in ("left", "right"):
        assert points.eye_pixel(c, (0, 0, 0), w, h, 0.06, eye=eye, azimuth_deg=az)[1] == w // 2


# --- the plan: media, daylight, pinned options, inline commands -----------------------------

def plan_of(rif_path: Path, rad_env, view: str | None = None, **kw) -> dict:
    sc = load_scene(str(rif_path), ROOT, view=view)
    env = dict(rad_env)
    env["RAYPATH"] = os.pathsep.join([env["RAYPATH"], sc.dir])
    return pl.build_plan(pl.PlanScene(sc.files, sc.dir, sc.viewpoint, model=sc.plan_model()),
                         pl.PlanConfig(base={"ad": 1024, "as": 512, "ar": 256, "aa": 0.15},
                                       user={"u": False}, **kw), env)


def test_plan_of_the_mist_room(rad_env, tmp_path):
    p = plan_of(MIST, rad_env)
    o = p["options"]
    assert [c["command"].split()[0] for c in p["inline_commands"]] == ["genbox", "genbox"]
    assert p["inline_commands"][1] == {"file": "fog.rad", "line": 2, "command":
                                       "genbox fogmat fogbox 2.3 2.8 2.8 | xform -t 1.5 0.1 0.1"}
    # the mist region: extent 2.8 m, extinction 0.25/m: -ms = min(2.8/10, 0.1/0.25)
    assert (o["ms"]["value"], o["ms"]["source"]) == (0.28, "scene")
    assert "fogmat" in o["ms"]["reason"] and "extent 2.8 m" in o["ms"]["reason"]
    # it sets its albedo and eccentricity, no global medium: -me/-ma/-mg not passed
    assert all(o[k]["value"] is None and o[k]["source"] == "off" for k in ("me", "ma", "mg"))
    assert p["media"][0]["material"] == "fogmat" and not p["media"][0]["viewpoint_inside"]
    # the .rif's options: render= -aa pinned, PENUMBRAS=False, DETAIL, QUALITY, INDIRECT
    assert o["aa"] == {"value": 0.2, "source": "rif", "reason": "model.rif render= -aa"}
    assert (o["dj"]["value"], o["dj"]["source"]) == (0, "rif")
    assert o["ar"]["source"] == "rif" and o["ar"]["value"] == int(16 * 4 / (10 / 3))
    assert p["target_accuracy"] == 0.03 and "QUALITY=MEDIUM" in p["model"]["target_accuracy"]
    # the interior ZONE is the enclosure: its 36 m3 and 4V/S
    e = p["analysis"]["enclosure"]
    assert e["bbox_volume_m3"] == 36 and e["mean_free_path_m"] == pytest.approx(
        4 * 36 / e["area_m2"], abs=1e-4)
    assert any(n.startswith("interior ZONE") for n in p["analysis"]["notes"])
    assert o["ab"]["value"] >= 1
    pl.write_plan(p, tmp_path / "plan.json")
    args = pl.plan_options(tmp_path / "plan.json")
    assert args[args.index("-ms") + 1] == "0.28"
    assert "-ms" in args and "-me" not in args and "-ma" not in args


def test_plan_media_rules(tmp_path, rad_env):
    """A mist without albedo gets rtrace's global -ma (said so); a viewpoint inside a mist
    takes its extinction as the global medium; an empty -me switches the rest off."""
    shutil.copytree(MIST.parent, tmp_path / "m")
    mats = tmp_path / "m" / "materials.rad"
    mats.write_text(mats.read_text().replace("0 7 .25 .25 .25 .9 .9 .9 .3", "0 3 .5 .5 .5"))
    o = plan_of(tmp_path / "m" / "model.rif", rad_env)["options"]
    assert o["ma"]["source"] == "default" and "only absorbs" in o["ma"]["reason"]
    assert o["ms"]["value"] == 0.2                      # 0.1 / 0.5 < 2.8 / 10
    inside = plan_of(MIST, rad_env, view="side")        # (2, 0.4, 1.5) is in the fog box
    oi = inside["options"]
    assert (oi["me"]["value"], oi["ma"]["value"], oi["mg"]["value"]) == \
        ("0.25 0.25 0.25", "0.9 0.9 0.9", 0.3)
    assert "inside mist region fogmat" in oi["me"]["reason"]
    # more bounces than -ab cheaply gives, local sources: still no photon map in a medium
    deep = plan_of(MIST, rad_env, photon_map={"min_bounces": 2})
    assert deep["lighting"]["method"] == "ambient"
    assert deep["lighting"]["reason"].startswith("participating medium (fogmat)")
    oy = plan_of(YARD, rad_env)["options"]
    assert oy["me"]["source"] == "rif" and oy["me"]["value"] == "0 0 0"
    assert all(oy[k]["value"] is None for k in ("ma", "mg", "ms"))


def test_plan_of_the_daylit_room_and_courtyard(rad_env):
    p = plan_of(DAY, rad_env)
    d = p["daylight"]
    assert d["skies"] == ["source skydome", "source ground"] and d["suns"] == ["source sun"]
    assert d["windows"][0]["surface"] == "polygon window"
    o = p["options"]
    assert o["ab"]["value"] >= 1
    # VARIABILITY=HIGH: 4 x -ad, enough for the window (a sky through 2.4 m2 of glass)
    assert o["ad"]["value"] == 4096 and "window" in o["ad"]["reason"]
    assert any("sun source sun" in r for r in d["reasons"])
    y = plan_of(YARD, rad_env)
    assert y["daylight"]["illum"] == ["polygon door"]
    assert any(n.startswith("exterior ZONE") for n in y["analysis"]["notes"])
    assert y["options"]["ab"]["source"] == "rif" and y["options"]["ab"]["value"] == 2
    assert y["lighting"]["reason"].startswith("model.rif render= pins -ab 2")
    # config rtrace wins over the .rif's render= -u+
    assert y["options"]["u"]["value"] is False and y["options"]["u"]["source"] == "user"
    assert "over the model.rif's render= -u +" in y["options"]["u"]["reason"]


def test_plan_table_lists_inline_commands_first(tmp_path, rad_env, capsys):
    p = plan_of(DAY, rad_env)
    pl.write_plan(p, tmp_path / "plan.json")
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "the scene runs 1 inline command(s) (from its folder):"
    assert err[1] == "  sky.rad:2: gensky 3 21 12 -a 45 -o 0 -m 0 +s"
    assert any(line.startswith("daylight: -ad:") for line in err)
    assert any(line.startswith("model: ") for line in err)


# --- the guard rails ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def guard_scene(tmp_path_factory, rad_env):
    d = tmp_path_factory.mktemp("guard")
    write(d, "m.rad", "void plastic grey 0 0 5 .5 .5 .5 0 0\nvoid light lamp 0 0 3 10 10 10\n")
    write(d, "room.rad", "!genbox grey room 4 3 3 -i\n!genbox grey table 1 1 0.8 | "
                         "xform -t 1.5 1 0\nlamp sphere bulb 0 0 4 2 1.5 2.8 0.05\n")
    write(d, "box.rif", "ZONE= I 0 4 0 3 0 3\nmaterials= m.rad\nscene= room.rad\n"
                        "view= inbox -vp 2 1.5 0.4 -vd 1 0 0\n"
                        "view= outzone -vp 6 1.5 1.5 -vd -1 0 0\n"
                        "view= ok -vp 1 1 1.5 -vd 1 0 0\n")
    write(d, "dark.rad", "void plastic grey 0 0 5 .5 .5 .5 0 0\n!genbox grey room 4 3 3 -i\n")
    write(d, "dark.rif", "scene= dark.rad\nview= -vp 1 1 1 -vd 0 1 0\n")
    # a room modelled with its normals outward: every ray from inside meets a back face
    write(d, "out.rad", "!genbox grey room 4 3 3\nlamp sphere bulb 0 0 4 2 1.5 2.8 0.05\n")
    write(d, "out.rif", "materials= m.rad\nscene= out.rad\nview= -vp 1 1 1.5 -vd 1 0 0\n")
    return d


def check(d: Path, name: str, view: str | None, env, av=()) -> dict:
    sc = load_scene(str(d / name), ROOT, view=view)
    p = pl.build_plan(pl.PlanScene(sc.files, sc.dir, sc.viewpoint, model=sc.plan_model()),
                      pl.PlanConfig(), env)
    octree = d / f"{name}.oct"
    octree.write_bytes(run(["oconv", "-f", *sc.files], env=env, cwd=d).stdout)
    return guards.check_scene(str(octree), sc.viewpoint, p, sc.zone,
                              ["-av", *av] if av else [], env)


def test_guard_rails(guard_scene, rad_env, tmp_path):
    r = check(guard_scene, "box.rif", "inbox", rad_env)
    assert len(r["errors"]) == 1 and "inside a closed object" in r["errors"][0]
    assert "1 x 1 x 0.8 m" in r["errors"][0]
    r = check(guard_scene, "box.rif", "outzone", rad_env)
    assert not r["errors"] and "outside the .rif's interior ZONE" in r["warnings"][0]
    r = check(guard_scene, "box.rif", "ok", rad_env)
    assert r["errors"] == [] and r["warnings"] == [] and r["probe"]["back_faces"] == 0
    r = check(guard_scene, "out.rif", None, rad_env)      # it spans the whole scene
    assert r["errors"] == [] and r["probe"]["back_faces"] > 0.9 * guards.PROBE_RAYS
    r = check(guard_scene, "dark.rif", None, rad_env)
    assert r["errors"] == ["the scene has no light source: no light, glow, illum or "
                           "spotlight surface with a radiance above 0 (and -av is 0): every "
                           "picture would be black"]
    r = check(guard_scene, "dark.rif", None, rad_env, av=("0.1", "0.1", "0.1"))
    assert not r["errors"] and "-av 0.1 0.1 0.1" in r["warnings"][0]
    with pytest.raises(guards.SceneCheckFailed, match="no light source"):
        guards.write_checks(check(guard_scene, "dark.rif", None, rad_env), tmp_path / "c.json")
    assert not (tmp_path / "c.json").exists() and not list(tmp_path.glob("*.tmp"))


def test_the_sun_window_hard_case_warns_of_the_sun_in_view(tmp_path, rad_env):
    sc = load_scene("hard/sun_window", ROOT)
    env = dict(rad_env)
    env["RAYPATH"] = os.pathsep.join([env["RAYPATH"], sc.dir])
    p = pl.build_plan(pl.PlanScene(sc.files, sc.dir, sc.viewpoint), pl.PlanConfig(), env)
    octree = tmp_path / "s.oct"
    octree.write_bytes(run(["oconv", "-f", *sc.files], env=env, cwd=sc.dir).stdout)
    r = guards.check_scene(str(octree), sc.viewpoint, p, None, [], env)
    assert not r["errors"] and any("the sun (source sun) is seen" in w for w in r["warnings"])
    assert p["daylight"]["suns"] == ["source sun"]


def test_inline_commands_follow_xform_includes(tmp_path):
    write(tmp_path, "a.rad", "!xform -t 1 0 0 b.rad\n# x\n!genbox m box 1 1 \\\n 1\n")
    write(tmp_path, "b.rad", "!genrev m r 't' 'z' 1\n")
    cmds = [(c["file"], c["line"], c["command"])
            for c in radscene.inline_commands(["a.rad"], tmp_path)]
    assert cmds == [("a.rad", 1, "xform -t 1 0 0 b.rad"), ("b.rad", 1, "genrev m r 't' 'z' 1"),
                    ("a.rad", 3, "genbox m box 1 1  1")]


# --- the whole workflow on a model that lives elsewhere -----------------------------------

@pytest.mark.workflow
def test_workflow_renders_a_rif_where_it_lies(tmp_path, rad_env):
    """The daylit room's .rif from a read-only folder outside the project, no points: it
    renders; nothing is written next to the model or into scenes/; k = 1 and stage V
    checks the stages against direct traces; the panorama faces the .rif's -vd (-Y, the
    window), so the bright window is in the centre of each eye."""
    from wfutil import smk

    model = tmp_path / "models" / "daylit"
    shutil.copytree(DAY.parent, model)
    before = sorted((p.name, p.stat().st_mtime_ns) for p in model.iterdir())
    scenes_before = sorted(str(p) for p in (ROOT / "scenes").rglob("*"))
    for f in [model, *model.iterdir()]:
        f.chmod(0o555 if f.is_dir() else 0o444)
    work = tmp_path / "work"
    cfg = {"output": {"width": 32, "height": 32}, "tiles": 2,
           "rtrace": {"ab": 1, "aa": 0.25, "ar": 32, "ad": 128, "as": 64, "lr": 6,
                      "lw": 0.01, "u": False},
           "scene": os.path.relpath(model / "model.rif", work)}
    try:
        p = smk(work, cfg, "all")
    finally:
        for f in [model, *model.iterdir()]:
            f.chmod(0o755 if f.is_dir() else 0o644)
    assert p.returncode == 0, p.out[-4000:]
    assert sorted((q.name, q.stat().st_mtime_ns) for q in model.iterdir()) == before
    assert sorted(str(q) for q in (ROOT / "scenes").rglob("*")) == scenes_before
    res = work / "results" / "model"
    import json
    plan = json.loads((res / "plan.json").read_text())
    assert [c["command"] for c in plan["inline_commands"]] == ["gensky 3 21 12 -a 45 -o 0 -m 0 +s"]
    assert plan["daylight"]["suns"] == ["source sun"] and plan["model"]["rif"].endswith(
        "model.rif")
    cal = json.loads((res / "calibration.json").read_text())
    assert cal["k"] == 1.0 and "no reference points" in cal["method"]
    for stage in "ABCDEF":
        v = json.loads((res / f"validation_{stage}.json").read_text())
        # nothing measured: no model check; every self-picked point's pixel agrees with
        # the luminance traced over its stage's footprint
        assert v["passed"] and v["rmse"] is None and v["rmse_traced"] is None
        assert v["disagree"] == [] and all(p["agrees"] for p in v["points"].values())
        assert v["reference"].startswith("direct traces over each pixel's footprint")
    assert len((res / "sample_points.csv").read_text().splitlines()) >= 3
    viewer = json.loads((res / "viewer" / "viewer.json").read_text())
    assert viewer["forward_azimuth_deg"] == pytest.approx(-90)
    lum = hdrio.read_cd(res / "E.hdr", rad_env) @ hdrio.LUM_WEIGHTS
    w = lum.shape[1]
    left = lum[:lum.shape[0] // 2]
    centre = left[:, 3 * w // 8:5 * w // 8].mean()
    seam = np.concatenate([left[:, :w // 8], left[:, -w // 8:]], axis=1).mean()
    assert centre > 2 * seam, (centre, seam)
    assert "scene check" not in p.out or "ERROR" not in p.out


def test_points_without_measured_luminances_are_traced_not_fitted(tmp_path):
    """An empty measured_cd_m2 cell: the point is read (measured None), nothing is fitted
    (k = 1, said so) and a stage is checked against the direct traces."""
    from radpano import calibration, validation

    csv_path = write(tmp_path, "points.csv", "point,x,y,z,measured_cd_m2,surface\n"
                                             "p1,1,0,1,,wall\np2,0,1,1,,floor\n")
    plist = points.load_points(csv_path)
    assert [p.measured for p in plist] == [None, None]
    r = calibration.calibrate("unused.oct", str(csv_path), (0, 0, 1), ["-ab", "1"], 4, True,
                              str(tmp_path / "c.json"), str(tmp_path / "c.csv"))
    assert r["k"] == 1.0 and not r["enabled"] and "not fitted" in r["method"]
    measured = {p.name: p.measured for p in plist}
    flat = {"p1": {"mean": 10.0, "std": 0.1, "min": 9.8, "max": 10.2, "samples": 64,
                   "n_eff": 20.0},
            "p2": {"mean": 20.0, "std": 0.2, "min": 19.6, "max": 20.4, "samples": 64,
                   "n_eff": 20.0}}
    traced = {"p1": 10.1, "p2": 19.9}
    ok = validation.write_table(tmp_path / "v.csv", tmp_path / "v.json", "E", measured,
                                {"p1": 10.2, "p2": 19.7}, traced, flat, 25.0, 0.03, 4)
    assert ok["passed"] and ok["rmse"] is None and ok["rmse_traced"] is None
    assert ok["relative_rms"] == pytest.approx(((0.02 ** 2 + 0.015 ** 2) / 2) ** 0.5)
    assert (tmp_path / "v.csv").read_text().splitlines()[1] == \
        "p1,,10.10,10.00,0.10,10.20,0.20,0.30,yes"
    bad = validation.write_table(tmp_path / "v.csv", tmp_path / "v.json", "E", measured,
                                 {"p1": 12.0, "p2": 20.0}, traced, flat, 25.0, 0.03, 4)
    with pytest.raises(validation.ValidationFailed,
                       match="point p1: the pixel reads 12 cd/m² where the luminance traced "
                             "over stage E's footprint is 10 ± 0.1"):
        validation.check(bad)
