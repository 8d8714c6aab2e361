"""The office scene: builds cleanly, has the paper's materials, size and visible points."""
from __future__ import annotations

import csv
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import ROOT, run
from wfutil import merged, smk

from radpano import cct

SCENE = ROOT / "scenes" / "office"
KEYS = {"name", "description", "files", "luminaire", "viewpoint", "points"}
LUMINAIRE_KEYS = {"ies", "cct_k", "positions"}
W = cct.LUMINANCE_WEIGHTS

# The paper's Table 1: material name in materials.rad -> reflectance rho.
TABLE1 = {
    "wall": 0.961, "floor": 0.757, "ceiling": 0.96,
    "curtain": 0.768, "blind_cord": 0.676, "curtain_accessories": 0.794,
    "desk": 0.767, "chair": 0.135, "cardfile_drawer": 0.756, "cardfile_edge": 0.719,
    "drawer_pull": 0.007, "top": 0.767, "laterals": 0.35,
    "keyboard": 0.047, "mouse": 0.04, "monitor": 0.002, "monitor_base": 0.413,
    "webcam": 0.007,
    "ac_front": 0.924, "ac_top": 0.812, "ac_controller": 0.901,
    "white_paper": 0.842, "yellow_paper": 0.789, "turquoise_journal": 0.457,
    "black_charger": 0.046,
    "phone_lightgray": 0.317, "phone_gray": 0.073, "phone_display": 0.073,
}
COLOURED = {"yellow_paper", "turquoise_journal"}


@pytest.fixture(scope="module")
def scene() -> dict:
    with open(SCENE / "scene.yaml") as f:
        return yaml.safe_load(f)


def read_points(scene) -> list[dict]:
    with open(SCENE / scene["points"], newline="") as f:
        return list(csv.DictReader(f))


def primitives(text: str) -> list[tuple[str, str, str, list[str], list[float]]]:
    """Radiance primitives of a scene file: (modifier, type, id, string args, real args).
    Comments and inline commands (lines starting with '!') are skipped."""
    lines = [ln.split("#", 1)[0] for ln in text.splitlines() if not ln.lstrip().startswith("!")]
    tok = " ".join(lines).split()
    out, i = [], 0
    while i < len(tok):
        mod, typ, ident = tok[i:i + 3]
        i += 3
        n = int(tok[i]); sargs = tok[i + 1:i + 1 + n]; i += 1 + n
        n = int(tok[i]); i += 1 + n  # integer args (always 0)
        n = int(tok[i]); rargs = [float(t) for t in tok[i + 1:i + 1 + n]]; i += 1 + n
        out.append((mod, typ, ident, sargs, rargs))
    return out


def build_luminaire(tmp: Path, env, rgb) -> Path:
    """ies2rad the shipped IES file at colour rgb, in metres; returns the .rad path."""
    p = run(["ies2rad", "-dm", "-t", "default", "-c", *(f"{c:.6f}" for c in rgb),
             "-o", str(tmp / "luminaire"), str(SCENE / "luminaire.ies")], env=env, text=True)
    assert p.stderr == "", p.stderr
    return tmp / "luminaire.rad"


def light_rgb(rad: Path) -> np.ndarray:
    lights = [p for p in primitives(rad.read_text()) if p[1] == "light"]
    assert len(lights) == 1
    return np.array(lights[0][4])


@pytest.fixture(scope="module")
def octree(tmp_path_factory, rad_env, scene) -> Path:
    """The scene as the workflow builds it: ies2rad at the CCT, xform to each position,
    then oconv (frozen, so rtrace runs anywhere) with the scene files in order."""
    tmp = tmp_path_factory.mktemp("office")
    lum = build_luminaire(tmp, rad_env, cct.cct_to_rgb(scene["luminaire"]["cct_k"]))
    placed = tmp / "luminaires.rad"
    with open(placed, "w") as out:
        for x, y, z in scene["luminaire"]["positions"]:
            p = run(["xform", "-t", str(x), str(y), str(z), str(lum)], env=rad_env, text=True)
            assert p.stderr == "", p.stderr
            out.write(p.stdout)
    oct_path = tmp / "office.oct"
    p = run(["oconv", "-f", str(placed), *scene["files"]], env=rad_env, cwd=SCENE)
    assert p.stderr == b"", p.stderr.decode()
    oct_path.write_bytes(p.stdout)
    return oct_path


def test_scene_yaml_keys_and_files(scene):
    assert set(scene) == KEYS
    assert scene["name"] == "office"
    assert isinstance(scene["description"], str) and "\n" not in scene["description"]
    assert set(scene["luminaire"]) == LUMINAIRE_KEYS
    assert scene["luminaire"]["cct_k"] == 3961
    for f in [*scene["files"], scene["luminaire"]["ies"], scene["points"]]:
        assert (SCENE / f).is_file(), f"{f} listed in scene.yaml is missing"
    for pos in [*scene["luminaire"]["positions"], scene["viewpoint"]]:
        assert len(pos) == 3 and all(isinstance(c, (int, float)) for c in pos)
    assert 1.1 <= scene["viewpoint"][2] <= 1.3, "seated eye height"
    pts = read_points(scene)
    assert list(pts[0]) == ["point", "x", "y", "z", "measured_cd_m2", "surface"]
    assert {p["point"]: float(p["measured_cd_m2"]) for p in pts} == {
        "A": 112, "B": 108, "C": 120, "D": 161, "E": 80}


def test_octree_builds_without_warnings(octree):
    assert octree.stat().st_size > 0


def test_table1_materials(scene):
    mats = {}
    for f in scene["files"]:
        for mod, typ, ident, _, rargs in primitives((SCENE / f).read_text()):
            if typ == "plastic":
                assert ident not in mats, f"material {ident} defined twice"
                mats[ident] = (mod, rargs)
    for name, rho in TABLE1.items():
        assert name in mats, f"Table 1 material {name} is not defined"
        mod, (r, g, b, spec, rough) = mats[name]
        assert mod == "void"
        total = (1 - spec) * (W[0] * r + W[1] * g + W[2] * b) + spec
        assert total == pytest.approx(rho, abs=1e-3), name
        if name not in COLOURED:
            assert r == g == b, f"{name} should be grey"
    for name in COLOURED:
        r, g, b = mats[name][1][:3]
        assert max(r, g, b) - min(r, g, b) > 0.2, f"{name} should be coloured"


def test_room_size_and_inward_normals(rad_env, scene):
    p = run(["getbbox", "-h", "room.rad"], env=rad_env, cwd=SCENE, text=True)
    xmin, xmax, ymin, ymax, zmin, zmax = map(float, p.stdout.split())
    assert (xmin, ymin, zmin) == (0, 0, 0)
    assert (xmax, ymax, zmax) == pytest.approx((4.1, 3.1, 3.0), abs=1e-9)
    # everything else stays inside the room
    p = run(["getbbox", "-h", *scene["files"]], env=rad_env, cwd=SCENE, text=True)
    assert list(map(float, p.stdout.split())) == pytest.approx([0, 4.1, 0, 3.1, 0, 3], abs=1e-9)
    centre = np.array([2.05, 1.55, 1.5])
    polys = [q for q in primitives((SCENE / "room.rad").read_text()) if q[1] == "polygon"]
    assert len(polys) == 6
    for _, _, ident, _, rargs in polys:
        v = np.array(rargs).reshape(-1, 3)
        normal = sum(np.cross(v[i], v[(i + 1) % len(v)]) for i in range(len(v)))
        assert np.dot(normal, centre - v[0]) > 0, f"{ident} faces outward"


def test_luminaire_colour_keeps_photometry(tmp_path, rad_env, scene):
    """ies2rad -c writes the RGB as given (no normalisation): a unit-luminance colour
    from cct.py leaves the light's luminance, hence the lumens, as for -c 1 1 1."""
    for sub in ("g", "c", "x2"):
        (tmp_path / sub).mkdir()
    grey = light_rgb(build_luminaire(tmp_path / "g", rad_env, (1, 1, 1)))
    double = light_rgb(build_luminaire(tmp_path / "x2", rad_env, (2, 2, 2)))
    assert double == pytest.approx(2 * grey), "ies2rad -c is a plain multiplier"
    rgb = cct.cct_to_rgb(scene["luminaire"]["cct_k"])
    col = light_rgb(build_luminaire(tmp_path / "c", rad_env, rgb))
    assert col == pytest.approx(rgb, rel=1e-5)
    assert np.dot(W, col) == pytest.approx(np.dot(W, grey), rel=1e-5)


def test_ies_file_flux_and_opening():
    lines = (SCENE / "luminaire.ies").read_text().splitlines()
    assert lines[0] == "IESNA:LM-63-2002"
    i = lines.index("TILT=NONE")
    nums = " ".join(lines[i + 1:]).split()
    lamps, lumens, mult, nv, nh, ptype, units, width, length, height = map(float, nums[:10])
    assert (ptype, units, width, length, height) == (1, 2, 0.6, 0.6, 0)
    rest = list(map(float, nums[13:]))
    nv, nh = int(nv), int(nh)
    vert, horiz, cand = rest[:nv], rest[nv:nv + nh], np.array(rest[nv + nh:])
    assert len(cand) == nv * nh and vert[0] == 0 and vert[-1] == 90 and horiz == [0]
    theta = np.radians(vert)
    flux = mult * np.trapezoid(cand * 2 * math.pi * np.sin(theta), theta)
    assert flux == pytest.approx(lamps * lumens, rel=0.01)


def test_luminaire_below_ceiling(tmp_path, rad_env, scene):
    lum = build_luminaire(tmp_path, rad_env, (1, 1, 1))
    for x, y, z in scene["luminaire"]["positions"]:
        xf = run(["xform", "-t", str(x), str(y), str(z), str(lum)], env=rad_env, text=True)
        p = run(["getbbox", "-h"], env=rad_env, input=xf.stdout, text=True)
        b = list(map(float, p.stdout.split()))
        assert b[:4] == pytest.approx([x - .3, x + .3, y - .3, y + .3], abs=1e-6)
        assert 2.99 < b[4] <= b[5] < 3.0


def test_points_visible_from_viewpoint(rad_env, scene, octree):
    """The ray from the viewpoint toward each point hits the point's surface there."""
    v = np.array(scene["viewpoint"], dtype=float)
    pts = read_points(scene)
    rays = ""
    for p in pts:
        d = np.array([float(p[c]) for c in "xyz"]) - v
        rays += " ".join(f"{c:.9g}" for c in (*v, *d)) + "\n"
    out = run(["rtrace", "-h", "-ab", "0", "-oLm", str(octree)],
              env=rad_env, input=rays, text=True).stdout.split("\n")
    for p, line in zip(pts, out):
        dist, mod = line.split()
        want = np.linalg.norm(np.array([float(p[c]) for c in "xyz"]) - v)
        assert float(dist) == pytest.approx(want, abs=1e-3), f"point {p['point']} occluded"
        assert mod == p["surface"].split(":")[0], f"point {p['point']} hits {mod}"


def test_scene_arguments_that_are_commands_and_aliases_across_lines(tmp_path, rad_env):
    """rad's scene= may hold a quoted command ('!gensky ... | xform ...'): oconv runs it,
    xform does not take one as an argument, so the scene reader hands every argument to
    xform as an inline command, in order. An alias's reference may stand on the next
    line (Radiance's own test models write `inherit alias base_mat1` then `base_mat`)."""
    from radpano import radscene
    (tmp_path / "a.rad").write_text(
        "void plastic base_mat\n0\n0\n5 .5 .5 .5 0 0\n"
        "inherit alias base_mat1\n\tbase_mat\n"
        "void alias red_mat base_mat\n"
        "base_mat1 sphere ball\n0\n0\n4 0 0 0 1\n")
    text = radscene.expand(["a.rad", "!genbox base_mat box 1 2 3"], tmp_path, rad_env)
    prims = radscene.parse(text)
    assert [(p.modifier, p.type, p.name) for p in prims[:4]] == [
        ("void", "plastic", "base_mat"), ("inherit", "alias", "base_mat1"),
        ("void", "alias", "red_mat"), ("base_mat1", "sphere", "ball")]
    assert prims[1].sargs == ["base_mat"] and prims[2].sargs == ["base_mat"]
    assert [p.type for p in prims[4:]] == ["polygon"] * 6        # genbox's box, after a.rad
    # without the reference on either line, the alias refers to its modifier
    alone = radscene.parse("mat alias copy\nmat sphere s\n0\n0\n4 0 0 0 1\n")
    assert alone[0].sargs == ["mat"] and alone[1].type == "sphere"


# ------------------------------------------------ broken scenes fail with the problem named, no partial artifact

@pytest.fixture
def scratch_scene():
    """A copy of the office as scenes/_test_<pid>_<n>/ (the workflow reads scenes next to
    the Snakefile), removed afterwards whatever happens."""
    made: list[Path] = []

    def make(edit) -> str:
        name = f"_test_{os.getpid()}_{len(made)}"
        d = ROOT / "scenes" / name
        made.append(d)
        shutil.copytree(ROOT / "scenes" / "office", d)
        edit(d)
        return name

    yield make
    for d in made:
        shutil.rmtree(d, ignore_errors=True)


@pytest.mark.workflow
def test_scene_naming_a_missing_file(tmp_path, scratch_scene):
    def edit(d: Path):
        y = (d / "scene.yaml").read_text().replace("details.rad]", "details.rad, nosuch.rad]")
        (d / "scene.yaml").write_text(y)
    name = scratch_scene(edit)
    p = smk(tmp_path, merged(scene=name), "all", extra=("-n",))
    assert p.returncode != 0 and "nosuch.rad" in p.out and "does not exist" in p.out, \
        p.out[-2000:]


@pytest.mark.workflow
def test_scene_without_luminaire_calibrates_nothing(tmp_path):
    """hard/black_room has no `luminaire:` (lamp.rad is a plain Radiance light): the
    luminaire file is empty and the calibration, though enabled, fits no flux factor."""
    import json
    from radpano.scene import load_scene
    assert load_scene("hard/black_room", ROOT).luminaire is None
    cfg = merged(scene="hard/black_room")
    cfg["calibration"] = {"enabled": True, "samples": 1}
    p = smk(tmp_path, cfg, "results/hard/black_room/calibration.json")
    assert p.returncode == 0, p.out[-3000:]
    res = tmp_path / "results/hard/black_room"
    lum = (res / "scene/luminaires_nominal.rad").read_text()
    assert all(line.startswith("#") for line in lum.splitlines()), lum
    cal = json.loads((res / "calibration.json").read_text())
    assert cal["k"] == 1.0 and cal["enabled"] is False
    assert "no luminaire" in cal["method"]
    # the scene's own source lights the points
    assert all(v > 0 for v in cal["nominal"].values()), cal


@pytest.mark.workflow
def test_scene_luminaire_entry_checked(tmp_path, scratch_scene):
    name = scratch_scene(lambda d: (d / "scene.yaml").write_text(
        (d / "scene.yaml").read_text().replace("positions:", "places:")))
    p = smk(tmp_path, merged(scene=name), "all", extra=("-n",))
    assert p.returncode != 0 and "luminaire needs ies, cct_k and positions" in p.out, \
        p.out[-2000:]


def bad_ies(d: Path):
    (d / "luminaire.ies").write_text("IESNA:LM-63-2002\nTILT=NONE\n1 3500 one 19\n")


def oconv_rejects(d: Path):
    with open(d / "details.rad", "a") as f:
        f.write("\nbroken polygon shard\n0\n0\n9 0 0 0 1 0 0 0 1 0\n")  # no such modifier


@pytest.mark.workflow
@pytest.mark.parametrize("edit,target,rule,log,needles", [
    (bad_ies, "scene/luminaires_nominal.rad", "luminaires", "luminaires_nominal",
     ("ies2rad", "luminaire.ies")),
    (oconv_rejects, "scene/nominal.oct", "octree", "octree_nominal", ("oconv", "broken")),
], ids=["bad IES file", "scene oconv rejects"])
def test_broken_scene_fails_its_rule(tmp_path, scratch_scene, edit, target, rule, log,
                                     needles):
    """The rule that meets the problem fails with one message, no Python traceback, its
    log names it, its output is removed."""
    name = scratch_scene(edit)
    p = smk(tmp_path, merged(scene=name), f"results/{name}/{target}")
    assert p.returncode != 0
    assert f"Error in rule {rule}" in p.out, p.out[-2000:]
    assert "Traceback (most recent call last)" not in p.out, p.out[-3000:]
    text = (tmp_path / f"results/{name}/logs/{log}.log").read_text()
    assert all(n in text for n in needles), text
    assert not (tmp_path / f"results/{name}/{target}").exists(), "a failed job's output survived"


@pytest.mark.workflow
@pytest.mark.parametrize("edit,needle", [
    (lambda y: y + "\n  : [unbalanced\n", "not valid YAML"),
    (lambda y: y + "colour: blue\n", "unknown key(s) colour"),
    (lambda y: y.replace("[3.075, 1.55, 2.995]]", "[3.075, 1.55]]"), "positions"),
])
def test_malformed_scene_description(tmp_path, scratch_scene, edit, needle):
    def apply(d: Path):
        (d / "scene.yaml").write_text(edit((d / "scene.yaml").read_text()))
    name = scratch_scene(apply)
    p = smk(tmp_path, merged(scene=name), "all", extra=("-n",))
    assert p.returncode != 0 and needle in p.out, p.out[-2000:]
    assert "Traceback" not in p.out, "a scene error must be one message, not a traceback"


HARD = sorted(p.parent.name for p in (ROOT / "scenes" / "hard").glob("*/scene.yaml"))


@pytest.mark.parametrize("scene", HARD)
def test_hard_scene_loads_and_compiles(tmp_path, rad_env, scene):
    """Each hard-case scene is a valid scene description whose files oconv accepts
    (bin/run_hard.py runs the whole workflow on them)."""
    from radpano.scene import load_scene
    sc = load_scene(f"hard/{scene}", ROOT)
    p = run(["oconv", "-f", *sc.files], env=rad_env, cwd=sc.dir)
    assert len(p.stdout) > 100, p.stderr
