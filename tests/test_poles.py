"""Comfortable poles (view.pole_merge, radpano/poles.py): the eyes' separation faded toward
zenith and nadir in every ray path, and followed by the validation's projection.

eqrays' own fade is tested in test_eqrays.py::test_pole_merge; here: the cal path's FADE
against eqrays -compat -pole (text, number for number), the two eyes one picture above
to_deg, the Python fade against eqrays' origins, a point near the zenith found in the
right pixel of each eye, the workflow's commands and the config's checks.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, run, tool
from test_eqrays import rays_fd
from radpano import footprint, points, poles
from radpano import raycmd

POLE = (60.0, 75.0)
VIEW = {"ipd": 0.06, "ex": 0.0, "ez": 0.0}


# ---------------------------------------------------------------- the cal path

@pytest.mark.parametrize("jitter", [0.0, 1.2])
@pytest.mark.parametrize("pole", [POLE, (10.0, 80.0), (0.0, 90.0)])
def test_cal_path_fade_equals_eqrays_compat(rad_both, jitter, pole):
    """cnt | rcalc with the cal file's EY redefined (ray_command's cal path) prints what
    eqrays -compat -pole prints, as text; and the fade changes the rays it should."""
    W, H, vp = 24, 40, [1.0, 2.0, 1.5]
    cmd, _ = raycmd.ray_command("cal", str(ROOT / "build/bin"), W, H, 0, H, jitter, vp, VIEW,
                            1, 0.0, pole)
    ref = run(["sh", "-c", cmd], env=rad_both).stdout.decode()
    args = ["-x", W, "-y", H, "-vp", *vp, "-ipd", 0.06, "-ex", 0, "-ez", 0, "-compat",
            "-pole", *pole, *(["-j", jitter] if jitter else []), "-fa"]
    ours = run([tool("eqrays"), *map(str, args)]).stdout.decode()
    assert ours.count("\n") == W * H and ours == ref
    plain, _ = raycmd.ray_command("cal", str(ROOT / "build/bin"), W, H, 0, H, jitter, vp, VIEW,
                              1, 0.0, None)
    unfaded = run(["sh", "-c", plain], env=rad_both).stdout.decode().splitlines()
    changed = sum(a != b for a, b in zip(ref.splitlines(), unfaded))
    assert 0 < changed < W * H or pole == (0.0, 90.0)


def test_cal_path_tiles_keep_the_fade(rad_env):
    W, H = 16, 24
    whole = run(["sh", "-c", raycmd.ray_command("cal", "x", W, H, 0, H, 1.2, [0, 0, 0], VIEW, 1,
                                            0.0, POLE)[0]], env=rad_env).stdout
    parts = b"".join(run(["sh", "-c", raycmd.ray_command("cal", "x", W, H, y0, y1, 1.2,
                                                     [0, 0, 0], VIEW, 1, 0.0, POLE)[0]],
                         env=rad_env).stdout for y0, y1 in ((0, 7), (7, 24)))
    assert parts == whole


# ---------------------------------------------------------------- eqrays, both eyes

def test_above_to_deg_both_eyes_are_one_ray():
    """Unjittered, each eye's row at |latitude| >= to_deg is the same rays, bit for bit;
    below from_deg the rays are the unfaded ones, bit for bit."""
    W, H = 16, 72                                     # 36 rows per eye, 5° each
    faded = rays_fd("-x", W, "-y", H, "-vp", 1, 2, 3, "-pole", *POLE).reshape(H, W, 6)
    plain = rays_fd("-x", W, "-y", H, "-vp", 1, 2, 3).reshape(H, W, 6)
    half = H // 2
    lat = np.degrees(np.abs(np.arcsin(faded[:half, 0, 5])))
    top = lat >= POLE[1]
    assert top.sum() == 6                              # 3 rows at each pole
    np.testing.assert_array_equal(faded[:half][top], faded[half:][top])
    assert (faded[:half][top][..., :3] == [1, 2, 3]).all()
    low = lat <= POLE[0]
    np.testing.assert_array_equal(faded[:half][low], plain[:half][low])
    np.testing.assert_array_equal(faded[half:][low], plain[half:][low])
    assert not np.array_equal(faded[:half][~low], plain[:half][~low])


def test_python_fade_is_eqrays_fade():
    """poles.fade at each row's altitude gives eqrays' eye offset (to rounding)."""
    W, H = 4, 360
    r = rays_fd("-x", W, "-y", H, "-pole", 57.5, 76.25)
    alt = np.arcsin(r[:, 5])
    az = np.arctan2(r[:, 4], r[:, 3])
    ey = r[:, 0] * -np.sin(az) + r[:, 1] * np.cos(az)
    sign = np.where(np.arange(len(r)) // W < H // 2, 1.0, -1.0)
    want = np.array([0.03 * poles.fade(a, (57.5, 76.25)) for a in alt]) * sign
    np.testing.assert_allclose(ey, want, rtol=0, atol=1e-15)
    f = [poles.fade(math.radians(d), POLE) for d in np.linspace(0, 90, 181)]
    assert f[120] == 1.0 and f[150] == 0.0 and all(np.diff(f) <= 0)
    assert poles.fade(math.radians(67.5), POLE) == pytest.approx(0.5)
    assert poles.fade(-1.2, POLE) == poles.fade(1.2, POLE)
    assert poles.fade(1.4, None) == 1.0


# ---------------------------------------------------------------- the validation's projection

def seeing_pixels(p: np.ndarray, rays: np.ndarray, W: int, H: int, eye: str) -> set:
    """The (row, col) of an eye's half that see point p: pixels whose own eye position
    looks at p in a direction inside that pixel (its azimuth and altitude within half a
    pixel of the pixel's centre; eqrays' geometry, docs/DESIGN.md §D)."""
    half = H // 2
    rr = rays.reshape(H, W, 6)[:half] if eye == "left" else rays.reshape(H, W, 6)[half:]
    v = p - rr[..., :3]
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    az = np.arctan2(v[..., 1], v[..., 0])
    alt = np.arcsin(np.clip(v[..., 2], -1, 1))
    col = (W - 1) / 2 - az * W / (2 * math.pi)
    row = half - 0.5 - (alt / math.pi + 0.5) * half
    rows, cols = np.mgrid[0:half, 0:W]
    dc = (col - cols + W / 2) % W - W / 2
    ok = (np.abs(dc) <= 0.5) & (np.abs(row - rows) <= 0.5)
    off = 0 if eye == "left" else half
    return {(int(r) + off, int(c)) for r, c in zip(*np.nonzero(ok))}


@pytest.mark.parametrize("alt_deg", [64.0, 68.0, 71.0])
def test_a_point_near_the_zenith_is_found_in_each_eyes_pixel(alt_deg):
    """A ceiling point 0.3 m from the viewpoint, inside the fade: eye_pixel (with the
    pole merge) names, in each eye, a pixel that sees it from its faded eye; and
    the unfaded projection does not (the fade moves the eye by millimetres, which at
    0.3 m is more than a pixel at this size)."""
    W, H, vp = 720, 720, np.array([0.4, -0.2, 1.5])
    rays = rays_fd("-x", W, "-y", H, "-vp", *vp, "-pole", *POLE, "-ipd", 0.06)
    az = math.radians(33.0)
    a = math.radians(alt_deg)
    p = vp + 0.3 * np.array([math.cos(az) * math.cos(a), math.sin(az) * math.cos(a),
                             math.sin(a)])
    missed = 0
    for eye in ("left", "right"):
        want = seeing_pixels(p, rays, W, H, eye)
        got = points.eye_pixel(tuple(p), tuple(vp), W, H, 0.06, eye=eye, pole=POLE)
        assert want and got in want, (eye, got, want)
        missed += points.eye_pixel(tuple(p), tuple(vp), W, H, 0.06, eye=eye) not in want
    assert missed >= 1


def test_footprint_rays_are_eqrays_rays_with_the_fade():
    """footprint.pixel_ray at a pixel centre is eqrays' (-pole) ray of that pixel."""
    W, H = 64, 64
    rays = rays_fd("-x", W, "-y", H, "-vp", 1, 2, 3, "-pole", *POLE).reshape(H, W, 6)
    for r in (0, 2, 5, 12):
        for eye, row in (("left", r), ("right", H // 2 + r)):
            o, d = footprint.pixel_ray(r, 7, W, H, (1, 2, 3), 0.06, 0.0, 0.0, 0.0, eye, POLE)
            np.testing.assert_allclose(o, rays[row, 7, :3], atol=1e-12)
            np.testing.assert_allclose(d, rays[row, 7, 3:], atol=1e-12)


# ---------------------------------------------------------------- the workflow's side

def test_ray_commands_carry_the_fade():
    cmd, _ = raycmd.ray_command("eqrays", "T", 8, 4, 0, 4, 1.2, [0, 0, 0], VIEW, 1, 0.0, POLE)
    assert cmd.endswith("-pole 60 75 -j 1.2 -seed 1 -ff")
    assert "-pole" not in raycmd.ray_command("eqrays", "T", 8, 4, 0, 4, 0, [0, 0, 0], VIEW, 1)[0]
    cal, _ = raycmd.ray_command("cal", "T", 8, 4, 0, 4, 0.0, [0, 0, 0], VIEW, 1, 0.0, POLE)
    assert "if(altitude,altitude,-altitude)" in cal and "*FADE" in cal


def test_the_config_defaults_and_the_papers():
    import yaml
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    paper = yaml.safe_load((ROOT / "config/paper.yaml").read_text())
    assert poles.pole_range(cfg["view"]) == POLE
    assert poles.pole_range({**cfg["view"], **paper["view"]}) is None


@pytest.mark.parametrize("value,named", [
    ({"from_deg": 75, "to_deg": 60}, "from_deg 75 and to_deg 60"),
    ({"from_deg": 60}, "{'from_deg': 60}"),
    ("60 75", "'60 75'"),
])
def test_a_bad_pole_merge_is_one_message(value, named):
    with pytest.raises(ValueError, match="view.pole_merge") as e:
        poles.pole_range({"pole_merge": value})
    assert named in str(e.value)


@pytest.mark.workflow
def test_a_bad_pole_merge_stops_the_workflow_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "snakemake", "-n", "-s", str(ROOT / "Snakefile"),
                        "-d", str(tmp_path), "--cores", "1", "--config",
                        "view={pole_merge: {from_deg: 80, to_deg: 70}}"],
                       capture_output=True, text=True)
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert "from_deg 80 and to_deg 70 must satisfy" in out and "Traceback" not in out


def test_image_luminance_reads_the_faded_pixel(tmp_path, rad_env):
    """Stage V's reading of a point's pixel (points.image_luminance, rule_validate) takes
    the pole merge, in either eye: a picture bright only in the pixels that see the point
    from their faded eyes reads bright there, and the unfaded projection reads the dark
    pixel beside it."""
    from conftest import write_hdr
    W, H, vp = 720, 720, (0.4, -0.2, 1.5)
    az, a = math.radians(33.0), math.radians(64.0)
    p = np.asarray(vp) + 0.3 * np.array([math.cos(az) * math.cos(a),
                                         math.sin(az) * math.cos(a), math.sin(a)])
    rgb = np.full((H, W, 3), 0.01)
    for eye in ("left", "right"):
        rgb[points.eye_pixel(tuple(p), vp, W, H, 0.06, eye=eye, pole=POLE)] = 2.0
    pic = tmp_path / "A.hdr"
    write_hdr(pic, rgb, rad_env)
    pt = points.Point("Z", tuple(p), 100.0, "ceiling")
    unfaded_dark = 0
    for eye in ("left", "right"):
        faded = points.image_luminance(pic, [pt], vp, 0.06, 0.0, 0.0, rad_env, eye=eye,
                                       pole=POLE)
        assert faded["Z"] == pytest.approx(2.0 * 179, rel=0.01), eye
        plain = points.image_luminance(pic, [pt], vp, 0.06, 0.0, 0.0, rad_env, eye=eye)
        unfaded_dark += plain["Z"] == pytest.approx(0.01 * 179, rel=0.01)
    assert unfaded_dark >= 1
