"""The staged workflow (A–F, T, V, exports) on a tiny office config: the DAG, caching,
tiles, eye order, the device-derived size and the paper's toolchain."""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
import yaml

from radpano import hdrio
from radpano import device, raycmd
from conftest import ROOT, radiance_or_skip, run
from wfutil import TINY, job_counts, merged, run_ok, smk

RES = "results/office"
STAGES = "ABCDEF"


@pytest.fixture(scope="module")
def staged(tiny_all):
    return tiny_all                     # conftest: the session's one tiny `all`


def pixels(path: Path, env) -> np.ndarray:
    return hdrio.read_with_pvalue(path, env)


@pytest.mark.workflow
def test_dry_run_lists_exactly_the_jobs(tmp_path):
    p = smk(tmp_path, TINY, "all", extra=("-n",))
    assert p.returncode == 0, p.out[-3000:]
    counts = job_counts(p.out)
    tiles = TINY.get("tiles", 4)
    # renders: A (pixel centres), os1 (B), os2 (C), os3 (D and E share it)
    assert counts == {
        "luminaires": 2, "octree": 2, "plan": 1, "photon_map": 2, "scene_check": 1, "calibrate": 1,
        "overture": 1, "trace_points": 1,
        "render_tile": 4 * tiles, "assemble": 4, "stage_unfiltered": 2, "filter": 3,
        "tonemap": 1, "export_png": 1, "export_exr": 1, "validate": 6, "trace_footprints": 6,
        "validation_summary": 1, "provenance": 1, "viewer_page": 1, "all": 1,
        # the glare study of the final stage: one job an eye, the table
        "glare_eye": 2, "glare_table": 1,
        # stage F: the first pass, 3 refinement passes, each traced in the tiles
        "adaptive_first": 1, "adaptive_mark": 3, "adaptive_trace": 4 * tiles,
        "adaptive_samples": 4, "adaptive_splat": 1, "stage_adaptive": 1,
    }


@pytest.mark.workflow
def test_every_artifact(staged, rad_env):
    res = staged / RES
    for s in STAGES:
        info = hdrio.header_info(res / f"{s}.hdr", rad_env)
        assert (info["width"], info["height"]) == (32, 32), s
        px = pixels(res / f"{s}.hdr", rad_env)
        assert np.isfinite(px).all() and (px >= 0).all() and px.max() > 0
    for name, sizes in {"render_os2.hdr": (64, 64), "render_os3.hdr": (96, 96)}.items():
        info = hdrio.header_info(res / name, rad_env)
        assert (info["width"], info["height"]) == sizes
    assert not list((res / "tiles").glob("*.hdr")), "tiles are temporary"
    assert not list((res / "F").glob("*/tiles/*")), "F's tiles are temporary"


@pytest.mark.workflow
def test_exports_open_with_the_right_size_and_channels(staged, rad_env):
    res = staged / RES
    for name, fmt in (("E_quest2.tif", "uint8"), ("E_quest2.png", "uint8"), ("E.exr", "float")):
        inp = oiio.ImageInput.open(str(res / name))
        assert inp is not None, oiio.geterror()
        spec = inp.spec()
        assert (spec.width, spec.height, spec.nchannels) == (32, 32, 3), name
        assert str(spec.format) == fmt, (name, spec.format)
        inp.close()
    # the EXR is stage E in absolute units: its pixels equal E.hdr's with EXPOSURE undone
    exr = oiio.ImageBuf(str(res / "E.exr")).get_pixels(oiio.FLOAT)
    e = pixels(res / "E.hdr", rad_env) / hdrio.header_info(res / "E.hdr", rad_env)["exposure"]
    np.testing.assert_allclose(exr, e, rtol=1e-6, atol=1e-9)
    tif = oiio.ImageBuf(str(res / "E_quest2.tif")).get_pixels(oiio.UINT8)
    png = oiio.ImageBuf(str(res / "E_quest2.png")).get_pixels(oiio.UINT8)
    np.testing.assert_array_equal(tif, png)
    assert 0 < tif.mean() < 255


@pytest.mark.workflow
def test_radius_change_reruns_only_e_and_what_follows(staged):
    cfg = merged(stages={"C": {"factor": 2, "radius": 0.6}, "D": {"factor": 3, "radius": 0.6},
                         "E": {"factor": 3, "radius": 0.5}})
    p = smk(staged, cfg, "all", extra=("-n",))
    assert p.returncode == 0, p.out[-3000:]
    counts = job_counts(p.out)
    # F reconstructs with E's radius: its splat follows (its passes do not); stage V traces
    # E's and F's footprints again (their Gaussian changed), no other stage's
    assert counts == {"filter": 1, "tonemap": 1, "export_png": 1, "export_exr": 1,
                      "validate": 2, "trace_footprints": 2, "validation_summary": 1, "provenance": 1,
                      "viewer_page": 1, "all": 1, "adaptive_splat": 1, "stage_adaptive": 1,
                      "glare_eye": 2, "glare_table": 1}      # the final stage F changed
    assert "results/office/E.hdr" in p.out and "results/office/D.hdr" not in \
        p.out.split("rule filter")[1].split("\n\n")[0]


@pytest.mark.workflow
def test_provenance(staged):
    doc = json.loads((staged / RES / "provenance.json").read_text())
    assert doc["radiance"].startswith("RADIANCE")
    assert len(doc["project_commit"]) == 40 or doc["project_commit"] == "unknown"
    assert {"eqrays", "gaussfilt", "devtone", "hdrstack"} <= set(doc["tools_sha256"])
    assert doc["config"]["output"]["width"] == 32 and doc["panorama"] == [32, 32]


@pytest.fixture(scope="module")
def single_tile(tmp_path_factory):
    return run_ok(tmp_path_factory.mktemp("onetile"), merged(tiles=1),
                  f"{RES}/render_A.hdr", f"{RES}/render_os3.hdr")


@pytest.fixture(scope="module")
def direct_tiles(tmp_path_factory):
    """Both renders with direct light only, in 1 tile and in 4 (one run each)."""
    cfg = merged(rtrace={"ab": 0, "dt": 0}, calibration={"enabled": False, "samples": 1},
                 validation={"max_rmse": 1000.0})     # no interreflection: a dark model
    base = tmp_path_factory.mktemp("direct_tiles")
    renders = (f"{RES}/render_A.hdr", f"{RES}/render_os3.hdr")
    return (run_ok(base / "one", {**cfg, "tiles": 1}, *renders),
            run_ok(base / "four", {**cfg, "tiles": 4}, *renders))


@pytest.mark.workflow
@pytest.mark.parametrize("render", ["render_A", "render_os3"])
def test_tiles_assemble_to_the_single_run_picture(direct_tiles, rad_env, render):
    """With direct light only and every source tested (-dt 0) a pixel depends on its ray
    alone: 4 tiles = 1 rtrace run, bit for bit (jitter included: eqrays' jitter is a hash
    of the pixel). (rtrace's random choices — which sources to test under -dt, ambient
    sampling — follow its ray counter, which restarts in each tile: that is why tiles
    with ambient bounces are close to, not equal to, a single run; see test_no_tile_seams.)"""
    one, four = direct_tiles
    np.testing.assert_array_equal(pixels(four / RES / f"{render}.hdr", rad_env),
                                  pixels(one / RES / f"{render}.hdr", rad_env))
    lines = hdrio.header_info(four / RES / f"{render}.hdr", rad_env)["lines"]
    assert any(line.startswith("rtrace") for line in lines) and any("hdrstack" in line
                                                                    for line in lines)


@pytest.mark.workflow
def test_no_tile_seams(staged, single_tile, rad_env):
    """With ambient bounces each tile adds values to its own copy of the overture, so
    tiles are not bit-exact. No tile boundary may show a larger row-to-row luminance step
    than the other rows of its eye, and the tiled picture stays close to one run's."""
    for render in ("render_A", "render_os3"):
        tiled = hdrio.luminance(pixels(staged / RES / f"{render}.hdr", rad_env))
        single = hdrio.luminance(pixels(single_tile / RES / f"{render}.hdr", rad_env))
        h = tiled.shape[0]
        step = np.abs(np.diff(tiled, axis=0)).mean(axis=1)        # step[r]: rows r → r+1
        seams = {y0 - 1 for y0, _ in raycmd.tile_ranges(h, TINY.get("tiles", 4))[1:]}
        seams.discard(h // 2 - 1)      # the eye split: left nadir next to right zenith
        others = [r for r in range(h - 1) if r not in seams and r != h // 2 - 1]
        assert seams and step[sorted(seams)].max() <= step[others].max(), render
        rel = np.abs(tiled - single).mean() / single.mean()
        assert rel < 0.03, (render, rel)


@pytest.mark.workflow
def test_left_eye_on_top(tmp_path, rad_env):
    """With direct light only (-ab 0) a pixel is a pure function of its ray, so the top
    half's pixels must equal rays traced from the left eye (+IPD/2 to the left of the
    view direction), and every later artifact keeps that order. The full separation at
    every row (no pole merge: rows 0 and 15 sit at 84 deg, where the default merge gives
    both eyes one ray; tests/test_poles.py has the merge)."""
    ipd = 0.3
    cfg = merged(view={"ipd": ipd, "ex": 0.0, "ez": 0.0, "pole_merge": None}, rtrace={"ab": 0},
                 calibration={"enabled": False, "samples": 1},
                 validation={"max_rmse": 1000.0})     # no interreflection: a dark model
    # the stages and the device picture (F and stage V add nothing to the eyes' order)
    wd = run_ok(tmp_path, cfg, *(f"{RES}/{s}.hdr" for s in "ABCDE"), f"{RES}/E_quest2.tif")
    res = wd / RES
    a = pixels(res / "A.hdr", rad_env)
    sc = yaml.safe_load((ROOT / "scenes/office/scene.yaml").read_text())
    vp = np.array(sc["viewpoint"], dtype=float)
    w = h = 32
    rows = [0, 3, 8, 12, 15]          # 15 and 0: either side of the eye split (rows 15, 16)
    rays = []
    for eye, off in (("left", 0), ("right", h // 2)):
        for r in rows:
            for c in range(0, w, 3):
                az = 2 * np.pi * ((w - 1) / 2 - c) / w
                alt = ((h / 2 - 0.5 - r) / (h / 2) - 0.5) * np.pi
                d = [np.cos(az) * np.cos(alt), np.sin(az) * np.cos(alt), np.sin(alt)]
                ey = ipd / 2 if eye == "left" else -ipd / 2
                o = vp + ey * np.array([-np.sin(az), np.cos(az), 0])
                rays.append((off + r, c, o, d))
    env = dict(rad_env)
    env["RAYPATH"] = f"{env['RAYPATH']}:{ROOT / 'scenes/office'}"
    text = "".join(f"{o[0]:.9g} {o[1]:.9g} {o[2]:.9g} {d[0]:.9g} {d[1]:.9g} {d[2]:.9g}\n"
                   for _, _, o, d in rays)
    # the render's own rtrace options: the plan's, with the tiny overrides and -ab 0
    from radpano import plan as planner
    opts = planner.plan_options(res / "plan.json")
    assert opts[opts.index("-ab") + 1] == "0"
    out = run(["rtrace", "-h", "-ov", "-faa", *opts, str(res / "scene/calibrated.oct")],
              env=env, input=text.encode(), cwd=wd).stdout.decode().split()
    traced = np.array(out, dtype=float).reshape(-1, 3)
    got = np.array([a[r, c] for r, c, _, _ in rays])
    np.testing.assert_allclose(got, traced, rtol=0.02, atol=1e-4)
    # every artifact keeps the eyes' order: each half matches its own eye of A best
    la = hdrio.luminance(a)
    top, bottom = la[:16], la[16:]
    assert np.abs(top - bottom).mean() > 0.02 * la.mean()      # the eyes really differ here
    arts = [hdrio.luminance(pixels(res / f"{s}.hdr", rad_env)) for s in "BCDE"]
    arts.append(oiio.ImageBuf(str(res / "E_quest2.tif")).get_pixels(oiio.FLOAT) @ [1, 1, 1.0])
    for art in arts:
        t, b = art[:16], art[16:]
        same = np.corrcoef(t.ravel(), top.ravel())[0, 1] + np.corrcoef(b.ravel(), bottom.ravel())[0, 1]
        swapped = np.corrcoef(t.ravel(), bottom.ravel())[0, 1] + np.corrcoef(b.ravel(), top.ravel())[0, 1]
        assert same > swapped


@pytest.mark.workflow
def test_paper_toolchain_end_to_end(staged, tmp_path, rad_env):
    """raygen cal, filter pfilt, tonemap normtiff: the paper's exact path runs the same DAG."""
    cfg = merged(raygen="cal", filter="pfilt", tonemap="normtiff")
    wd = run_ok(tmp_path, cfg, "all")
    ours, paper = staged / RES, wd / RES
    log = (paper / "logs").glob("render_os1_0.log")
    assert list(log)
    for s in STAGES:
        lo = hdrio.luminance(pixels(ours / f"{s}.hdr", rad_env),
                             hdrio.header_info(ours / f"{s}.hdr", rad_env)["exposure"])
        lp = hdrio.luminance(pixels(paper / f"{s}.hdr", rad_env),
                             hdrio.header_info(paper / f"{s}.hdr", rad_env)["exposure"])
        assert lo.shape == lp.shape == (32, 32)
        # the same scene and lighting: the median luminance agrees (pfilt's exposure undone;
        # the median, since at 32 x 32 a jittered sample more or less on the luminaires —
        # or wrapped through a pole by the cal — moves the mean by 10 %)
        assert abs(np.median(lo) / np.median(lp) - 1) < 0.05, s
    # stage A: the cal renders row H/2 from the left eye, eqrays from the right; every row
    # sees the same rays but for that, and differs only by rtrace's arithmetic on them
    # (the ambient values their slightly different float origins pick up: measured ≤ 0.02
    # per sample, ≤ 0.0015 a row on average). Row 16 is at 84° of latitude, where the
    # default pole merge (view.pole_merge, 60°-75°) leaves no eye offset: its two eyes are
    # one ray, so the cal's off-by-one eye (the luminaire from one eye: 30 per sample
    # without the merge; tests/test_poles.py::test_cal_path_fade_equals_eqrays_compat has
    # the rays) no longer shows there
    a_ours = pixels(ours / "A.hdr", rad_env)
    a_paper = pixels(paper / "A.hdr", rad_env)
    diff = np.abs(a_ours - a_paper)
    assert diff.mean(axis=(1, 2)).max() < 0.01 * a_ours.mean(), diff.mean(axis=(1, 2))
    assert "pfilt" in hdrio.header_info(paper / "C.hdr", rad_env)["lines"][-1] or any(
        "pfilt" in line for line in hdrio.header_info(paper / "C.hdr", rad_env)["lines"])
    tif = oiio.ImageBuf(str(paper / "E_quest2.tif")).get_pixels(oiio.UINT8)
    assert tif.shape == (32, 32, 3) and 0 < tif.mean() < 255


def test_device_profiles_derive_the_panorama_size():
    dev = device.load_device("quest2", ROOT)
    assert device.device_panorama(dev) == (5760, 5760)          # 1832/104 x 360 = 6342, capped
    paper = yaml.safe_load((ROOT / "config/paper.yaml").read_text())
    assert device.output_size(paper["output"], dev) == (5760, 5760)
    default = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    w, h = device.output_size(default["output"], dev)
    assert w == h and h % 2 == 0 and w < 5760
    for name in ("quest3", "valve-index"):
        d = device.load_device(name, ROOT)
        w, h = device.device_panorama(d)
        assert w == h and w % 2 == 0 and w <= d["max_panorama_px"][0]
        assert d["sources"]
    with pytest.raises(device.DeviceError, match="does not exist"):
        device.load_device("nosuch", ROOT)


# The paper's options, as its text gives them (Methods and Results; the design notes list
# the same): the rendering parameters of every rtrace run, the Quest 2 panorama (5760 x
# 5760 over-under), the oversampled stages C and D (x2 and x3 shrunk by a Gaussian of radius
# .6) and the chosen E (x3, radius .55), normtiff's -h -s with the headset's primaries and
# white, 100 cd/m2 and gamma 2.2, and the validation RMSE it reached (15.65 cd/m2).
PAPER_RTRACE = {"dt": 0.05, "dj": 0, "ds": 0.15, "dc": 0.75, "dr": 3, "dp": 512, "st": 0.15,
                "ab": 3, "aa": 0.1, "ar": 512, "ad": 4096, "as": 2048, "lr": 8, "lw": 0.005}
PAPER_STAGES = {"C": (2, 0.6), "D": (3, 0.6), "E": (3, 0.55)}
PAPER_DEVICE = "-p 0.708 0.292 0.17 0.797 0.131 0.046 0.3127 0.329 -u 100 -g 2.2"


def deep_merged(base: dict, over: dict) -> dict:
    """Snakemake's --configfile: nested keys of the later file replace the earlier's."""
    out = dict(base)
    for k, v in over.items():
        out[k] = deep_merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) \
            else v
    return out


def test_paper_yaml_pins_every_option_of_the_paper():
    """config/config.yaml + config/paper.yaml (as `--configfile config/paper.yaml` merges
    them) give each of the paper's options its value. The rtrace ones are pinned under
    `rtrace:`, which wins over the plan, so no scene analysis can change them."""
    cfg = deep_merged(yaml.safe_load((ROOT / "config/config.yaml").read_text()),
                      yaml.safe_load((ROOT / "config/paper.yaml").read_text()))
    pinned = {k: v for k, v in cfg["rtrace"].items() if k in PAPER_RTRACE}
    assert pinned == PAPER_RTRACE, set(PAPER_RTRACE.items()) ^ set(pinned.items())
    dev = device.load_device(cfg["device"], ROOT)
    assert device.output_size(cfg["output"], dev) == (5760, 5760)
    assert {s: (cfg["stages"][s]["factor"], cfg["stages"][s]["radius"])
            for s in PAPER_STAGES} == PAPER_STAGES
    assert cfg["tonemap_flags"].split() == ["-h", "-s"]
    assert device.device_flags(dev).split() == PAPER_DEVICE.split()
    assert cfg["validation"]["max_rmse"] == 15.65


def test_bad_device_profile_is_named(tmp_path):
    bad = tmp_path / "config" / "devices"
    bad.mkdir(parents=True)
    (bad / "schema.json").write_text((ROOT / "config/devices/schema.json").read_text())
    (bad / "x.yaml").write_text("name: X\nper_eye_px: [10]\n")
    with pytest.raises(device.DeviceError, match="x.yaml"):
        device.load_device("x", tmp_path)


@pytest.fixture(scope="module")
def source_built(tmp_path_factory):
    """The tiny office's stage-A render with the Radiance built from source (radiance:
    source), or a skip saying why there is none."""
    radiance_or_skip("source")
    return run_ok(tmp_path_factory.mktemp("source"), merged(radiance="source"),
                  f"{RES}/render_A.hdr", f"{RES}/plan.json")


@pytest.mark.workflow
def test_stage_a_render_with_both_radiances(staged, source_built, rad_env):
    """The same tiny stage-A render (plan, overture, tiles; this tiny config needs no
    photon map) with the wheel's Radiance 6.0a and the one built from source (6.0.2):
    the same plan, and pixels equal to the last bit (oconv and rtrace compute the same),
    each header naming the rtrace that made it. Their mkpmap differ (test_lighting)."""
    ours, theirs = staged / RES, source_built / RES
    assert json.loads((ours / "plan.json").read_text()) == \
        json.loads((theirs / "plan.json").read_text())
    def software(path: Path) -> str:
        head = path.read_bytes().split(b"\n\n", 1)[0].decode(errors="replace")
        return re.search(r"^SOFTWARE= (.*)$", head, re.M).group(1)
    assert software(ours / "render_A.hdr").startswith("RADIANCE 6.0a")
    assert software(theirs / "render_A.hdr").startswith("RADIANCE 6.0.2")
    a, b = pixels(ours / "render_A.hdr", rad_env), pixels(theirs / "render_A.hdr", rad_env)
    assert a.shape == b.shape and np.array_equal(a, b)


def test_provenance_names_the_source_build(tmp_path, monkeypatch):
    """With Radiance from source on PATH, provenance.json records the build: its
    version line, the source's digest and tarball checksum, libtiff's origin."""
    from radpano import provenance, radenv
    try:
        bindir, _ = radenv.source_dirs()
    except radenv.RadianceNotFound as exc:
        pytest.skip(str(exc))
    monkeypatch.setenv("PATH", f"{bindir}{os.pathsep}{os.environ['PATH']}")
    tools = tmp_path / "tools"
    tools.mkdir()
    doc = provenance.provenance(str(tools), "RADIANCE 6.0.2", str(ROOT), [4, 4], {}, {})
    build = doc["radiance_build"]
    assert doc["rtrace"] == str(bindir / "rtrace")
    assert build["version"].startswith("RADIANCE 6.0.2") and len(build["radiance_digest"]) == 64
    assert build["libtiff_source"] and "rtrace" in build["programs"]
