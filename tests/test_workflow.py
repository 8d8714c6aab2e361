"""The workflow end to end on the office scene at a tiny size, and its start-up checks."""
from __future__ import annotations

import csv
import json
import os
import subprocess

import numpy as np
import pytest
import yaml

from radpano import hdrio, validation
from conftest import ROOT

from wfutil import TINY, copy_run, job_counts, merged, smk


@pytest.fixture(scope="module")
def tiny_run(tiny_all):
    return tiny_all                     # conftest: the session's one tiny `all`


@pytest.mark.workflow
def test_stage_a_picture(tiny_run, rad_env):
    pic = tiny_run / "results/office/A.hdr"
    info = hdrio.header_info(pic, rad_env)
    assert (info["width"], info["height"]) == (32, 32)
    rgb = hdrio.read_with_pvalue(pic, rad_env)
    assert np.isfinite(rgb).all() and (rgb >= 0).all()
    lum = hdrio.luminance(rgb)
    assert lum.mean() > 1.0                              # the room is lit
    # the luminaire on the ceiling is the brightest thing: it sits in the upper rows of an eye
    r, _ = np.unravel_index(np.argmax(lum[:16]), lum[:16].shape)
    assert r < 8


@pytest.mark.workflow
@pytest.mark.parametrize("stage", ["A", "B", "C", "D", "E", "F"])
def test_validation_outputs(tiny_run, stage, rad_env):
    """Each stage's table at 32² with the default validation (no threshold loosened): the
    measured, the traced, the footprint's traced luminance and the pixel, which is the
    stage's own picture's pixel at the point (read back here); the model's RMSE is the
    traced points' against the measured ones."""
    from radpano import points as pts
    res = tiny_run / "results/office"
    rows = list(csv.DictReader(open(res / f"validation_{stage}.csv")))
    assert [r["point"] for r in rows] == ["A", "B", "C", "D", "E"]
    assert [float(r["measured"]) for r in rows] == [112, 108, 120, 161, 80]
    traced = json.loads((res / "points_traced.json").read_text())
    for r in rows:
        assert float(r["simulated"]) > 0 and float(r["footprint"]) > 0
        assert float(r["traced"]) == pytest.approx(traced[r["point"]], abs=0.006)
        assert float(r["difference"]) == pytest.approx(
            float(r["simulated"]) - float(r["footprint"]), abs=0.011)
        assert r["agrees"] == "yes"
    summary = json.loads((res / f"validation_{stage}.json").read_text())
    assert summary["passed"] and summary["model_passed"] and summary["rmse"] > 0
    assert summary["picture"] == f"results/office/{stage}.hdr"
    sc = yaml.safe_load((ROOT / "scenes/office/scene.yaml").read_text())
    plist = pts.load_points(ROOT / "scenes/office/points.csv")
    own = pts.image_luminance(res / f"{stage}.hdr", plist, sc["viewpoint"], 0.06, 0, 0,
                              rad_env)
    assert {n: round(v, 2) for n, v in own.items()} == {
        r["point"]: float(r["simulated"]) for r in rows}
    model = validation.rmse([112, 108, 120, 161, 80], [traced[n] for n in "ABCDE"])
    assert summary["rmse_traced"] == pytest.approx(model)
    cal = json.loads((res / "calibration.json").read_text())
    assert cal["k"] > 0 and cal["rmse_fit"] <= cal["rmse_nominal"] + 1e-9


@pytest.mark.workflow
def test_calibration_scales_the_luminaire(tiny_run, rad_env):
    """The calibrated scene is the nominal one with the flux times k (same traces)."""
    from radpano import points as pts
    res = tiny_run / "results/office"
    cal = json.loads((res / "calibration.json").read_text())
    sc = yaml.safe_load((ROOT / "scenes/office/scene.yaml").read_text())
    plist = pts.load_points(ROOT / "scenes/office" / sc["points"])
    env = dict(rad_env)
    env["RAYPATH"] = os.pathsep.join([env["RAYPATH"], str(ROOT / "scenes/office")])
    opts = ["-ab", "0"]                      # direct light only: deterministic and linear
    # run from the work directory: the luminaire's data file is named relative to it
    nom = pts.trace_luminance(res / "scene/nominal.oct", sc["viewpoint"], plist, opts, env,
                              samples=1, cwd=tiny_run)
    calib = pts.trace_luminance(res / "scene/calibrated.oct", sc["viewpoint"], plist, opts,
                                env, samples=1, cwd=tiny_run)
    # rtrace prints 7 significant digits, ies2rad the scaled output to 6 (-m k to 9 digits):
    # the two traces agree to 2e-5, so k applied twice (or not at all) fails wherever
    # |k - 1| is above that, as the office's is
    assert abs(cal["k"] - 1) > 1e-3
    for n in nom:
        assert calib[n] == pytest.approx(cal["k"] * nom[n], rel=2e-5)


@pytest.mark.workflow
def test_second_run_has_nothing_to_do(tiny_run):
    p = smk(tiny_run, TINY, "all", extra=("-n",))
    assert p.returncode == 0
    assert "Nothing to be done" in p.stdout + p.stderr


@pytest.mark.workflow
def test_threshold_fails_the_workflow(tmp_path):
    p = smk(tmp_path, merged(validation={"max_rmse": 0.001}), "all")
    assert p.returncode != 0
    assert "exceeds validation.max_rmse = 0.001" in p.out
    res = tmp_path / "results/office"
    assert not list(res.glob("validation_*.csv")), "a failed validation leaves no table"
    assert list(res.glob("[A-E].hdr"))                      # the renders themselves were fine


@pytest.mark.workflow
def test_thresholds_between_the_runs_own_values(tiny_run, tmp_path):
    """Stage V's checks end to end, at thresholds placed between the values this run
    measured (whatever the lighting makes of them): a max_rmse just below the model's
    traced RMSE fails every stage naming the model, just above passes; a footprint floor
    between two stages' largest relative differences from their footprints (sigmas 0,
    so the floor alone decides where a pixel averages many rays) fails exactly the
    stages footprint.within says fail; a stage_spread between the two largest spreads of
    a flat point's pixel/footprint ratios across A-F fails the summary naming only the
    worst point. Only validation reruns (a copy of the tiny run)."""
    from radpano import footprint as fpm
    wd = copy_run(tiny_run, tmp_path / "wd")
    res = wd / "results/office"

    def runs() -> dict[str, dict]:
        return {s: json.loads((res / f"validation_{s}.json").read_text()) for s in "ABCDEF"}

    first = runs()
    model = first["A"]["rmse_traced"]
    assert all(r["rmse_traced"] == model for r in first.values())
    p = smk(wd, merged(validation={"max_rmse": model * (1 - 1e-6)}), "all",
            extra=("--keep-going",))
    assert p.returncode != 0
    for s in first:
        assert f"validation of stage {s}: the model's luminances traced at the points: " \
               f"RMSE {model:.2f}" in p.out, (s, p.out[-3000:])

    # each stage's need: the floor its worst point needs, with sigmas 0
    need = {s: max(abs(v["simulated"] - v["footprint"]) / v["footprint"]
                   for v in r["points"].values()) for s, r in first.items()}
    ranked = sorted(set(need.values()))
    assert len(ranked) > 2 and ranked[-1] > ranked[-2] > 0, need
    cut = (ranked[-1] + ranked[-2]) / 2
    p = smk(wd, merged(validation={"footprint_floor": cut, "footprint_sigmas": 0}), "all",
            extra=("--keep-going",))
    for s, r in first.items():
        fails = any(not fpm.within(v["simulated"], {"mean": v["footprint"],
                                                     "std": v["footprint_std"],
                                                     "min": v["footprint_min"],
                                                     "max": v["footprint_max"],
                                                     "n_eff": v["n_eff"], "samples": 64},
                                   cut, 0) for v in r["points"].values())
        said = f"validation of stage {s}: point" in p.out
        assert said == fails, (s, need[s], cut, p.out[-3000:])
        assert (res / f"validation_{s}.json").exists() == (not fails), s
    assert (p.returncode != 0) == any(f"validation of stage {s}: point" in p.out for s in first)

    names = [n for n in first["A"]["points"]
             if all(r["points"][n]["footprint_std"] <= 0.1 * r["points"][n]["footprint"]
                    for r in first.values())]
    spread = {}
    for n in names:
        v = [r["points"][n]["simulated"] / r["points"][n]["footprint"] for r in first.values()]
        spread[n] = max(v) - min(v)
    top = sorted(spread.values())
    assert len(top) >= 2 and top[-1] > top[-2] > 0, spread
    validation_ = {"stage_spread": top[-1] * (1 + 1e-6)}
    p = smk(wd, merged(validation=validation_), "all")
    assert p.returncode == 0, p.out[-3000:]
    table = {r["stage"]: r["rmse"] for r in csv.DictReader(open(res / "validation.csv"))}
    assert table == {s: f"{r['rmse']:.2f}" for s, r in first.items()}
    validation_["stage_spread"] = (top[-1] + top[-2]) / 2
    p = smk(wd, merged(validation=validation_), "all")
    assert p.returncode != 0
    assert "do not share one lighting solution" in p.out, p.out[-3000:]
    for n, v in spread.items():
        assert (f"point {n}: stages give" in p.out) == (v == top[-1]), (n, v, top)


@pytest.mark.workflow
@pytest.mark.parametrize("over,needle", [
    ({"colour": "blue"}, "colour"),
    ({"output": {"width": -3, "height": 32}}, "width"),
    ({"output": {"width": 32, "height": 31}}, "height"),
    ({"rtrace": {"ab": "many"}}, "ab"),
    ({"raygen": "magic"}, "raygen"),
])
def test_schema_errors_name_the_key(tmp_path, over, needle):
    p = smk(tmp_path, merged(**over), "all", extra=("-n",))
    assert p.returncode != 0
    assert needle in p.out and "ValidationError" in p.out, p.out[-2000:]


@pytest.mark.workflow
def test_missing_scene(tmp_path):
    p = smk(tmp_path, merged(scene="nosuch"), "all", extra=("-n",))
    assert p.returncode != 0 and "scene 'nosuch'" in p.out and "does not exist" in p.out


@pytest.mark.workflow
def test_radiance_missing_is_one_clear_message(tmp_path):
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin"
    p = smk(tmp_path, merged(radiance="system"), "all", extra=("-n",), env=env)
    assert p.returncode != 0 and "no rtrace is on PATH" in p.out


def test_the_rules_environment(tmp_path):
    """radenv.workflow_env: SOURCE_DATE_EPOCH kept when given, else the last commit's time;
    this Python's bin/ first on PATH; Radiance on PATH and RAYPATH; the scene folder last."""
    from radpano import radenv
    base = {"PATH": "/usr/bin:/bin"}
    commit = subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%ct"],
                            capture_output=True, text=True).stdout.strip()
    env = radenv.workflow_env(base, ROOT, tmp_path, "pyradiance")
    assert env["SOURCE_DATE_EPOCH"] == (commit or env["SOURCE_DATE_EPOCH"])
    assert env["SOURCE_DATE_EPOCH"].isdigit()
    parts = env["PATH"].split(os.pathsep)
    assert parts[0].endswith("bin") and "pyradiance" in parts[0] and parts[1] == str(tmp_path)
    assert radenv.check_radiance(env).startswith("RADIANCE")
    assert env["RAYPATH"].split(os.pathsep)[:2] == [".", str(ROOT / "cal")]
    given = radenv.workflow_env({**base, "SOURCE_DATE_EPOCH": "12345"}, ROOT, tmp_path,
                                "pyradiance")
    assert given["SOURCE_DATE_EPOCH"] == "12345"
    scene = radenv.with_scene_dir(env, "/some/scene")
    lib = env["RAYPATH"].split(os.pathsep)[2]
    assert lib.endswith("lib") and "pyradiance" in lib
    assert scene["RAYPATH"].split(os.pathsep) == [".", str(ROOT / "cal"), "/some/scene", lib]
    assert base == {"PATH": "/usr/bin:/bin"}      # the caller's mapping is not changed


def test_a_users_raypath_is_searched_after_radiances_library(tmp_path):
    """The user's RAYPATH (a complete Radiance library, say) comes after the project's cal/,
    the scene's folder and Radiance's lib/; a job's environment, which already holds them,
    gives the same RAYPATH again (the order does not drift between the main process and
    a cluster job)."""
    from radpano import radenv
    user = {"PATH": "/usr/bin:/bin", "RAYPATH": "/opt/ray/lib:/home/me/cal"}
    env = radenv.with_scene_dir(radenv.workflow_env(user, ROOT, tmp_path, "pyradiance"),
                                "/some/scene")
    parts = env["RAYPATH"].split(os.pathsep)
    assert parts[:3] == [".", str(ROOT / "cal"), "/some/scene"]
    assert "pyradiance" in parts[3] and parts[4:] == ["/opt/ray/lib", "/home/me/cal"]
    again = radenv.with_scene_dir(radenv.workflow_env(env, ROOT, tmp_path, "pyradiance"),
                                  "/some/scene")
    assert again["RAYPATH"] == env["RAYPATH"]


def test_auto_takes_the_source_build_where_there_is_one(tmp_path):
    """`radiance: auto` (the default): make radiance's build when build/radiance holds
    one (its rtrace and build.json), else the pinned wheel."""
    from radpano import radenv
    assert radenv.chosen_source(tmp_path / "none") == "pyradiance"
    prefix = tmp_path / "built"
    (prefix / "bin").mkdir(parents=True)
    (prefix / "bin" / "rtrace").write_text("#!/bin/sh\n")
    assert radenv.chosen_source(prefix) == "pyradiance"      # no build.json: not a build
    (prefix / "build.json").write_text("{}\n")
    assert radenv.chosen_source(prefix) == "source"
    env = radenv.radiance_env("auto", {"PATH": "/usr/bin"})
    want = "source" if radenv.chosen_source() == "source" else "pyradiance"
    first = env["PATH"].split(os.pathsep)[0]
    assert (str(radenv.SOURCE_PREFIX) in first) == (want == "source")
    assert yaml.safe_load((ROOT / "config/config.yaml").read_text())["radiance"] == "auto"


# ---------------------------------------------------------------- the headset target
HEADSET_32 = {"output": {"width": 32, "height": 32}}


@pytest.mark.workflow
def test_headset_target_is_the_study_picture_alone(tiny_run, tmp_path, rad_env):
    """`snakemake headset` at the tiny run's size: the final stage (F), its validation,
    stage T of it, its EXR, provenance and a viewer of F alone, in results/office/headset/,
    the same bytes as the default run's F (one workflow), nothing of A-E made, nothing of
    the default run's touched."""
    wd = copy_run(tiny_run, tmp_path / "run")
    res = wd / "results/office"
    before = {p: p.stat().st_mtime_ns for p in res.rglob("*") if p.is_file()}
    p = smk(wd, merged(headset=HEADSET_32), "headset")
    assert p.returncode == 0, p.out[-4000:]
    hs = res / "headset"
    for name in ["F.hdr", "validation_F.csv", "F_quest2.tif", "F_quest2.png", "F.exr",
                 "provenance.json", "viewer/viewer.json"]:
        assert (hs / name).is_file(), name
    assert not [s for s in "ABCDE" if (hs / f"{s}.hdr").exists()]
    # the same bytes but for the folder the header's commands name
    assert ((hs / "F.hdr").read_bytes().replace(b"results/office/headset/", b"results/office/")
            == (res / "F.hdr").read_bytes())
    rows = list(csv.DictReader(open(hs / "validation_F.csv")))
    assert rows and all(r["agrees"] == "yes" for r in rows)
    info = hdrio.header_info(hs / "F.hdr", rad_env)
    assert (info["width"], info["height"]) == (32, 32)
    manifest = json.loads((hs / "viewer/viewer.json").read_text())
    assert [(e["name"], e.get("linear")) for e in manifest["stages"]] == [("T", "F"), ("F", None)]
    assert sorted(f.name for f in (hs / "viewer").glob("*.hdr")) == ["F.hdr"]
    after = {p: p.stat().st_mtime_ns for p in res.rglob("*")
             if p.is_file() and hs not in p.parents}
    assert after == before


def _headset_dry_run(tmp_path, config, extra=()):
    p = smk(tmp_path, config, "headset", extra=("-n", "-p", *extra))
    assert p.returncode == 0, p.out[-3000:]
    return p.out, job_counts(p.out)


@pytest.mark.workflow
def test_headset_target_at_the_devices_size_by_default(tmp_path):
    out, jobs = _headset_dry_run(tmp_path, TINY)
    # the Quest 2's 5760 x 5760, whatever the default run's size (TINY: 32 x 32)
    assert "aamark -x 5760 -y 5760 -f 3" in out
    assert "results/office/headset/F.hdr" in out
    # only the headset run's jobs, and no render of A-E (F traces its own rays)
    assert jobs and all(r == "headset" or r.startswith("headset_") for r in jobs), jobs
    assert "headset_render_tile" not in jobs and "headset_filter" not in jobs, jobs
    assert jobs["headset_adaptive_trace"] == 4 * 4          # 4 passes x the config's 4 tiles


@pytest.mark.workflow
def test_headset_stage_e_is_the_papers_picture(tmp_path):
    cfg = merged(headset={**HEADSET_32, "stage": "E", "tiles": 3})
    out, jobs = _headset_dry_run(tmp_path, cfg)
    assert "results/office/headset/E_quest2.tif" in out
    assert not any(r.startswith("headset_adaptive") for r in jobs), jobs
    assert jobs["headset_render_tile"] == 3 and jobs["headset_filter"] == 1, jobs
    # config/paper.yaml names E, at the device's size
    paper = yaml.safe_load((ROOT / "config/paper.yaml").read_text())
    out, jobs = _headset_dry_run(tmp_path / "paper", paper)
    assert "results/office/headset/E_quest2.tif" in out and "-x 17280 -y 17280" in out
    assert jobs["headset_render_tile"] == 64, jobs


@pytest.mark.workflow
@pytest.mark.parametrize("over,needle", [
    ({"stage": "D"}, "stage"),
    ({"output": {"width": 32, "height": 33}}, "height"),
    ({"folder": "../elsewhere"}, "folder"),
])
def test_headset_config_errors_name_the_key(tmp_path, over, needle):
    p = smk(tmp_path, merged(headset=over), "headset", extra=("-n",))
    assert p.returncode != 0
    assert needle in p.out and "ValidationError" in p.out, p.out[-2000:]
