"""The files a scene names, found as rad finds them from the model's folder (issue 28):
`./` names beside the model, a missing file named with the line that names it before any
render, Radiance's standard library and the user's RAYPATH, Radiance's fatal line whole."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from conftest import ROOT
from radpano import octree, radenv, scenefiles
from radpano.radscene import parse

MODELS = ROOT / "tests" / "data" / "models"
RELATIVE = MODELS / "relative_files"
MISSING = MODELS / "missing_files"


def workflow_env(scene_dir: Path, user_raypath: str | None = None) -> dict[str, str]:
    """The environment the workflow's rules get (radenv), with the scene's folder."""
    base = {k: v for k, v in os.environ.items() if k != "RAYPATH"}
    if user_raypath:
        base["RAYPATH"] = user_raypath
    env = radenv.radiance_env("pyradiance", base)
    return radenv.with_scene_dir(env, str(scene_dir))


def build(model: Path, work: Path, env: dict[str, str]) -> Path:
    """The model's octree built as the workflow builds it, from the working dir `work`."""
    lum = work / "lum.rad"
    lum.write_text("")
    out = work / "scene.oct"
    files = ["materials.rad", "room.rad"]
    cwd = os.getcwd()
    os.chdir(work)
    try:
        octree.build_octree(str(lum), files, str(model), str(out), str(work / "oct.log"), env)
    finally:
        os.chdir(cwd)
    return out


def trace(oct_: Path, ray: str, env: dict[str, str], cwd: Path) -> list[float]:
    p = subprocess.run(["rtrace", "-h", "-ab", "0", str(oct_)], input=ray + "\n", env=env,
                       cwd=cwd, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return [float(x) for x in p.stdout.split()]


def test_files_named_relative_to_the_model_are_found_from_any_working_directory(tmp_path):
    """'./pics/wall.hdr', './pics/uv.cal' and './objects/flood.dat' resolve beside the
    model, as under rad, though rtrace and mkpmap run in the working directory: the east
    wall shows the picture's colour (0.25 : 0.5 : 0.75), the lamp its data file's
    distribution. Without the relocation rtrace stops: cannot find './pics/uv.cal'."""
    work = tmp_path / "work"
    work.mkdir()
    env = workflow_env(RELATIVE)
    oct_ = build(RELATIVE, work, env)
    assert "made absolute" in (work / "oct.log").read_text()
    r, g, b = trace(oct_, "2 1.5 1.4 1 0 0", env, work)
    assert r > 0 and g / r == pytest.approx(2, rel=0.02) and b / r == pytest.approx(3, rel=0.02)
    # the lamp's brightdata: 1 straight down, 0.1 straight up (flood.dat)
    down = trace(oct_, "2 1.5 1.0 0 0 1", env, work)[0]
    up = trace(oct_, "2 1.5 2.9 0 0 -1", env, work)[0]
    assert down == pytest.approx(10 * up, rel=0.05)
    # mkpmap reads the same patterns and data from the working directory
    p = subprocess.run(["mkpmap", "-apg", str(work / "g.gpm"), "1000", str(oct_)],
                       env=env, cwd=work, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    # the same scene compiled as it is, from the working directory: rtrace cannot find it
    plain = work / "plain.oct"
    with open(plain, "wb") as fo:
        subprocess.run(["oconv", "-f", "materials.rad", "room.rad"], cwd=RELATIVE, env=env,
                       stdout=fo, check=True)
    q = subprocess.run(["rtrace", "-h", str(plain)], input="2 1.5 1.4 1 0 0\n", env=env,
                       cwd=work, capture_output=True, text=True)
    assert q.returncode != 0 and "./pics/uv.cal" in q.stderr


def test_a_scene_without_dot_names_is_compiled_as_before(tmp_path):
    """The office names no file relative to its folder: its octree is oconv's of its own
    files run from its folder, byte for byte (so the office's pictures are unchanged)."""
    office = ROOT / "scenes" / "office"
    files = ["materials.rad", "room.rad", "furniture.rad", "details.rad", "computer.rad"]
    env = workflow_env(office)
    lum = tmp_path / "lum.rad"
    lum.write_text("void light l\n0\n0\n3 1 1 1\nl sphere s\n0\n0\n4 2 2 2.5 0.1\n")
    out = tmp_path / "a.oct"
    octree.build_octree(str(lum), files, str(office), str(out), str(tmp_path / "log"), env)
    with open(tmp_path / "b.oct", "wb") as fo, open(lum) as fi:
        subprocess.run(["oconv", "-f", "-", *files], cwd=office, env=env, stdin=fi,
                       stdout=fo, check=True)
    assert out.read_bytes() == (tmp_path / "b.oct").read_bytes()


def test_missing_files_stop_before_any_render_naming_file_and_line(tmp_path):
    """A picture beside the model that is not there, two patterns from Radiance's
    supplementary library (not in the wheel's lib/) and an included scene file that is
    missing: one message each, naming the file, the primitive and the line that names it;
    the library's with what to set; no octree is left behind."""
    work = tmp_path / "work"
    work.mkdir()
    with pytest.raises(octree.OctreeError) as exc:
        build(MISSING, work, workflow_env(MISSING))
    msg = str(exc.value)
    assert "picture './pics/poster.hdr' of colorpict 'poster' (named in materials.rad " \
           "line 2) does not exist" in msg
    assert "'picture.cal' of colorpict 'poster'" in msg
    assert "'brick.cal' of brightfunc 'bricks' (named in materials.rad line 12)" in msg
    assert msg.count("Radiance's standard library") == 2 and "set RAYPATH" in msg
    assert "'!xform -t 1 1 0 ./objects/table.rad' (room.rad line 2) failed" in msg
    assert "cannot find file" in msg
    assert not (work / "scene.oct").exists() and not list(work.glob("*.tmp"))


def test_an_inline_commands_missing_program_stops_the_scene(tmp_path):
    """A generator the shell cannot find (Radiance's source build once lacked genblinds):
    xform reads an empty file and only warns, so the blinds would silently be left out;
    the scene check names the program and the command's line instead, no octree left."""
    model = tmp_path / "model"
    model.mkdir()
    (model / "materials.rad").write_text("void plastic grey 0 0 5 .5 .5 .5 0 0\n")
    (model / "room.rad").write_text(
        "!genbox grey box 1 1 1\n"
        "!radpano_no_such_generator grey blind 1 48 | xform -rz -90 -t 1 2 3\n")
    work = tmp_path / "work"
    work.mkdir()
    with pytest.raises(octree.OctreeError) as exc:
        build(model, work, workflow_env(model))
    msg = str(exc.value)
    assert "program 'radpano_no_such_generator' not found" in msg
    assert "'!radpano_no_such_generator grey blind 1 48 | xform -rz -90 -t 1 2 3' (room.rad " \
           "line 2)" in msg
    assert "genbox" not in msg
    assert not (work / "scene.oct").exists()


def test_a_picture_there_under_another_extension_is_pointed_out(tmp_path):
    """Radiance's library renamed its .pic pictures .hdr (the classic office names
    pine.pic; the library has pine.hdr): the message names the one that is there."""
    model, lib, work = tmp_path / "model", tmp_path / "lib", tmp_path / "work"
    for d in (model, lib, work):
        d.mkdir()
    (lib / "pine.hdr").write_bytes(b"#?RADIANCE\n")
    (model / "materials.rad").write_text(
        "void colorpict pine 7 red green blue pine.pic . frac(Lu) frac(Lv) 0 0\n"
        "pine plastic wood 0 0 5 .5 .5 .5 0 0\n")
    (model / "room.rad").write_text("!genbox wood box 1 1 1\n")
    with pytest.raises(octree.OctreeError) as exc:
        build(model, work, workflow_env(model, str(lib)))
    msg = str(exc.value)
    assert "picture 'pine.pic' of colorpict 'pine' (named in materials.rad line 1)" in msg
    assert f"the same picture under another name is there ({lib / 'pine.hdr'})" in msg


@pytest.mark.parametrize("shell_line", [
    "sh: 1: genblinds: not found",                    # dash, Debian's /bin/sh
    "bash: line 1: genblinds: command not found",      # bash
    "/bin/sh: 3: genblinds: not found",
])
def test_the_shells_not_found_lines_name_the_program(shell_line):
    stderr = f"xform: warning - empty file\n{shell_line}\nxform: (!genblinds x): warning\n"
    assert scenefiles.missing_programs(stderr) == ["genblinds"]
    assert scenefiles.missing_programs("xform: (x.rad): warning - empty file\n") == []


def test_a_users_raypath_supplies_the_library(tmp_path):
    """With the user's RAYPATH naming a folder that holds brick.cal and picture.cal, those
    two are found (after radpano's cal/ and Radiance's lib/); what is really missing still
    stops the run."""
    lib = tmp_path / "ray"
    lib.mkdir()
    (lib / "brick.cal").write_text("brick = 1;\n")
    (lib / "picture.cal").write_text("pic_u = 0; pic_v = 0;\n")
    work = tmp_path / "work"
    work.mkdir()
    env = workflow_env(MISSING, str(lib))
    assert env["RAYPATH"].split(os.pathsep)[-1] == str(lib)
    with pytest.raises(octree.OctreeError) as exc:
        build(MISSING, work, env)
    msg = str(exc.value)
    assert "brick.cal" not in msg and "picture.cal" not in msg
    assert "./pics/poster.hdr" in msg and "table.rad" in msg


def test_references_by_type_and_getpaths_rules(tmp_path):
    """The string arguments Radiance opens, by type ('.' is no file; a text given inline
    is no text file); a '.' name never searches RAYPATH, any other name does, in order."""
    text = ("void colorpict p\n7 red green blue ./a.hdr picture.cal u v\n0\n0\n"
            "void brightdata d\n5 f x.dat . a b\n0\n0\n"
            "void colortext t\n2 helvet.fnt .\n0\n0\n"
            "void mixtext m\n5 one two helvet.fnt . words\n0\n0\n"
            "void BSDF b\n6 0 w.xml 0 0 1 .\n0\n0\n"
            "void instance i\n1 ../tree.oct\n0\n0\n")
    refs = [(r.name, r.kind) for r in scenefiles.references(parse(text))]
    assert refs == [("./a.hdr", "picture"), ("picture.cal", "function file"),
                    ("x.dat", "data file"), ("helvet.fnt", "font"), ("helvet.fnt", "font"),
                    ("w.xml", "BSDF file"), ("../tree.oct", "octree")]
    model, first, second = (tmp_path / d for d in ("model", "first", "second"))
    for d in (model, first, second):
        d.mkdir()
    (first / "x.dat").write_text("1\n")
    (second / "x.dat").write_text("2\n")
    (second / "y.cal").write_text("y=1;\n")
    (model / "y.cal").write_text("y=2;\n")
    path = [str(first), str(second)]
    assert scenefiles.resolve("x.dat", model, path) == first / "x.dat"
    assert scenefiles.resolve("y.cal", model, path) == second / "y.cal"
    assert scenefiles.resolve("./y.cal", model, path) == model / "y.cal"
    assert scenefiles.resolve("./x.dat", model, path) is None
    # RAYPATH's "." is the working directory, where rtrace runs (the luminaires' data
    # file is named from there), not the model's folder
    assert scenefiles.resolve("x.dat", model, ["."], workdir=first) == first / "x.dat"
    assert scenefiles.resolve("y.cal", model, ["."], workdir=first) is None


def test_relocation_keeps_every_real_bit_for_bit():
    """The rewritten scene reads back as the same primitives: names made absolute, nothing
    else touched (reals written as Python's shortest round-trip form)."""
    text = ("void colorpict p\n7 red green blue ./pics/a.hdr . u v\n0\n"
            "3 0.1 3.0000000000000004 -1e-300\n")
    prims = parse(text)
    moved = parse(scenefiles.write_scene(scenefiles.relocate(prims, "/m")))
    assert moved[0].sargs == ["red", "green", "blue", "/m/pics/a.hdr", ".", "u", "v"]
    assert moved[0].fargs == prims[0].fargs


def test_radiances_fatal_line_is_kept_whole_behind_warnings():
    """Fifty warnings before the fatal line: the message is the fatal line, whole."""
    fatal = ("rtrace: system - cannot find function file \"picture.cal\": No such file or "
             "directory " + "x" * 400)
    err = "".join(f"oconv: warning - non-planar vertex {i} in polygon 'p{i}'\n"
                  for i in range(50)) + fatal + "\n"
    msg = radenv.radiance_error(err)
    assert msg.startswith(fatal) and "50 warning(s)" in msg
    assert "non-planar" not in msg


def test_a_name_is_found_in_files_a_command_reads(tmp_path):
    """A file a scene= command turns (`!xform -rx 90 picture`, as a Y-up model is read)
    is searched for the line that names a missing file, extension or none."""
    (tmp_path / "picture").write_text("void colorpict p\n7 red green blue pine.pic "
                                      "picture.cal pic_u pic_v\n0\n0\n")
    assert scenefiles.where_named("pine.pic", ["!xform -rx 90 picture"], tmp_path) == \
        "picture line 2"
    assert scenefiles.where_named("pine.pic", ["!genbox m b 1 1 1"], tmp_path) == ""


def test_an_expected_failure_ends_a_rule_with_one_line():
    """rulerun: radpano's errors (RuntimeError, ValueError, OSError and theirs) end the job
    with one message naming what failed; anything else is a bug and keeps its traceback."""
    from radpano import rulerun

    def fail():
        raise octree.OctreeError("scene: picture './x.hdr' does not exist")

    with pytest.raises(SystemExit) as exc:
        rulerun.run(fail, "octree")
    assert exc.value.code == "octree: scene: picture './x.hdr' does not exist"
    with pytest.raises(KeyError):
        rulerun.run(lambda: {}["bug"], "octree")
    assert rulerun.run(lambda: 3, "octree") == 3
