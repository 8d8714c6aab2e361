"""What accuracy costs in time: image metrics on synthetic pictures with known answers, the
sweep's job list (one render per (factor, jitter)), and the report targets on a tiny
office config."""
from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml

from radpano import metrics
from conftest import ROOT
from wfutil import job_counts, merged, run_ok, smk

RES = "results/office"

# ---------------------------------------------------------------- synthetic pictures


def coverage(h: int, w: int, inside, k: int) -> np.ndarray:
    """Fraction of each pixel inside a region, from k × k samples at sub-pixel centres."""
    s = (np.arange(k) + 0.5) / k
    y = (np.arange(h)[:, None] + s[None, :]).ravel()
    x = (np.arange(w)[:, None] + s[None, :]).ravel()
    inside_ = inside(y[:, None], x[None, :]).astype(float)
    return inside_.reshape(h, k, w, k).mean(axis=(1, 3))


def scene(h: int = 32, w: int = 32, k: int = 64) -> np.ndarray:
    """Two eyes, each a dark wall with a bright diagonal band and a bright disc: edges at
    every angle, 10 … 200 cd/m²."""
    def inside(y, x):
        yy = y % (h // 2)
        band = np.abs((x - 0.8 * yy) - 6.3) < 3.1
        disc = (x - 22.4) ** 2 + (yy - 8.3) ** 2 < 4.7 ** 2
        return band | disc
    return 10 + 190 * coverage(h, w, inside, k)


def blur(img: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur, periodic across the seam, per eye mirrored at the poles."""
    r = int(math.ceil(4 * sigma))
    t = np.arange(-r, r + 1)
    g = np.exp(-t**2 / (2 * sigma**2))
    g /= g.sum()
    out = []
    for p in np.split(img, 2):
        x = np.pad(p, ((0, 0), (r, r)), mode="wrap")
        x = sum(g[i] * x[:, i:i + p.shape[1]] for i in range(len(g)))
        y = np.pad(x, ((r, r), (0, 0)), mode="symmetric")
        out.append(sum(g[i] * y[i:i + p.shape[0]] for i in range(len(g))))
    return np.vstack(out)


@pytest.fixture(scope="module")
def ref():
    return scene()


def test_identical_pictures_have_zero_error(ref):
    edges = metrics.edge_mask(ref, 0.1)
    errs = metrics.image_errors(ref, ref.copy(), edges)
    assert errs == {"rel_rmse": 0.0, "rel_rmse_edges": 0.0, "pu_ssim_err": pytest.approx(0, abs=1e-12)}


def test_an_offset_gives_offset_over_mean(ref):
    w = metrics.solid_angle_weights(*ref.shape)
    mean = (ref * w).sum() / w.sum()
    assert metrics.rel_rmse(ref + 5.0, ref) == pytest.approx(5.0 / mean, rel=1e-12)
    mask = np.zeros(ref.shape, bool)
    mask[3:5, 7:9] = True
    m = (ref * w * mask).sum() / (w * mask).sum()
    assert metrics.rel_rmse(ref - 2.0, ref, mask) == pytest.approx(2.0 / m, rel=1e-12)
    # an error of 4 on one eye and none on the other (both eyes weigh the same): the root
    # of the mean square, sqrt(16 / 2) = 2.83, where a mean absolute error would give 2
    err = np.zeros(ref.shape)
    err[: ref.shape[0] // 2] = 4.0
    assert metrics.rel_rmse(ref + err, ref) == pytest.approx(math.sqrt(8) / mean, rel=1e-12)
    # errors of −1 and +3 on alternate columns: sqrt((1 + 9) / 2) = 2.24 (mean absolute
    # error 2, mean error 1)
    err = np.where(np.arange(ref.shape[1]) % 2, 3.0, -1.0) * np.ones(ref.shape)
    assert metrics.rel_rmse(ref + err, ref) == pytest.approx(math.sqrt(5) / mean, rel=1e-12)


def test_solid_angle_weights_follow_latitude():
    w = metrics.solid_angle_weights(8, 4)
    lat = (0.5 - (np.arange(4) + 0.5) / 4) * math.pi
    np.testing.assert_allclose(w[:4, 0], np.cos(lat))
    np.testing.assert_allclose(w[4:], w[:4])                # both eyes alike
    assert (w[:, 0:1] == w).all()


def test_edge_mask_finds_the_step_and_not_the_eye_split():
    img = np.full((16, 16), 10.0)
    img[:, 8:] = 100.0                                      # steps at column 8 and the seam
    img[8:] = img[8:][:, ::-1]                              # right eye mirrored: a split
    m = metrics.edge_mask(img, 0.25)
    assert m.sum() == 64
    cols = set(np.nonzero(m)[1])
    assert cols <= {0, 7, 8, 15}                            # beside a step, seam included
    g = metrics.log_gradient(img)
    assert g[7, 3] == 0 and g[8, 3] == 0                    # no gradient across the split


def test_more_blur_more_error(ref):
    edges = metrics.edge_mask(ref, 0.1)
    errs = [metrics.image_errors(blur(ref, s), ref, edges) for s in (0.4, 0.8, 1.6)]
    for key in ("rel_rmse", "rel_rmse_edges", "pu_ssim_err"):
        vals = [e[key] for e in errs]
        assert 0 < vals[0] < vals[1] < vals[2], (key, vals)
    # the error lives at the edges: the edge pixels err more than the whole picture
    assert all(e["rel_rmse_edges"] > 1.5 * e["rel_rmse"] for e in errs)


def test_aliased_edges_order_by_samples_per_pixel(ref):
    """Point sampling (1 ray a pixel, jaggies) errs more than 2 × 2 and 4 × 4 box
    supersampling of the same scene; the exact area coverage (64 × 64) is the reference."""
    edges = metrics.edge_mask(ref, 0.1)
    sampled = {k: scene(k=k) for k in (1, 2, 4)}
    errs = {k: metrics.image_errors(v, ref, edges) for k, v in sampled.items()}
    for key in ("rel_rmse", "rel_rmse_edges", "pu_ssim_err"):
        assert errs[1][key] > errs[2][key] > errs[4][key] > 0, (key, errs)


def rgb(lum: np.ndarray) -> np.ndarray:
    return np.repeat(lum[:, :, None], 3, axis=2)


def test_flip_orders_blur_and_aliasing_and_keeps_the_eyes_apart(ref):
    assert metrics.flip_error(rgb(ref), rgb(ref.copy()), 16) == 0.0
    blurred = [metrics.flip_error(rgb(blur(ref, s)), rgb(ref), 16) for s in (0.4, 0.8, 1.6)]
    assert 0 < blurred[0] < blurred[1] < blurred[2] < 1, blurred
    aliased = [metrics.flip_error(rgb(scene(k=k)), rgb(ref), 16) for k in (1, 2, 4)]
    assert aliased[0] > aliased[1] > aliased[2] > 0, aliased
    # a change in the lower eye only: judged on that eye alone, its error is twice the
    # two-eye mean (both eyes weigh the same). A FLIP run across the split would spread
    # the lower eye's error into the upper eye's border rows and break the equality.
    h = ref.shape[0] // 2
    test = ref.copy()
    test[h:] = blur(ref, 1.0)[h:]
    both = metrics.flip_error(rgb(test), rgb(ref), 16)
    lower = metrics.flip_error(rgb(test[h:]), rgb(ref[h:]), 16, panels=1)
    assert lower > 0 and both == pytest.approx(lower / 2, rel=1e-12)
    with pytest.raises(ValueError, match="same H×W×3 shape"):
        metrics.flip_error(rgb(ref), rgb(ref[:-2]), 16)
    with pytest.raises(ValueError, match="pixels per degree must be positive, got 0"):
        metrics.flip_error(rgb(ref), rgb(ref), 0)


def test_pu21_is_the_published_curve():
    v = metrics.pu21(np.array([0.001, 0.005, 1.0, 100.0, 10000.0, 1e6]))
    assert v[0] == v[1] and v[-1] == v[-2]                  # clamped to 0.005 … 10000
    assert np.all(np.diff(v[1:-1]) > 0)
    assert v[3] == pytest.approx(256.38, abs=0.05)          # 100 cd/m² ≈ 8-bit white


def test_pareto_front():
    cost = [1, 2, 3, 4, 2]
    err = [5, 3, 3, 1, 4]
    assert metrics.pareto_front(cost, err) == [True, True, False, True, False]


# ---------------------------------------------------------------- the workflow

SMALL = {"sweep": {"radii": [0.5, 0.6], "factors": [1, 2], "jitter": [True, False],
                   "F_thresholds": [8]},
         "accuracy": {"reference_factor": 3, "ab": [1, 2], "ad": [64], "aa": [0.3],
                      "converged": {"ab": 3, "aa": 0.2, "ad": 256, "as": 128, "ar": 64},
                      # the tiny run's "converged" (-ab 3) is far from path tracing: the
                      # check is run but its limit lifted (test_lighting tests it bites)
                      "check": {"ab": 20, "ad": 256, "agreement": 1.0},
                      "photons": [20000], "bandwidths": [50], "paper": None,
                      "point_samples": 2, "grid": [6, 3]}}


def small(**over) -> dict:
    cfg = merged(**SMALL)
    for k, v in over.items():
        cfg[k] = {**cfg[k], **v}
    return cfg


def test_old_configs_still_validate():
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    schema = json.loads((ROOT / "config/schema.json").read_text())
    jsonschema.validate(cfg, schema)
    for key in ("sweep", "accuracy"):
        cfg.pop(key)
    jsonschema.validate(cfg, schema)
    bad = {**cfg, "sweep": {"radii": [0.5], "factors": [0], "jitter": [True]}}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)


@pytest.mark.workflow
def test_sweep_job_list_has_one_render_per_factor_and_jitter(tmp_path):
    p = smk(tmp_path, small(), "sweep", extra=("-n",))
    assert p.returncode == 0, p.out[-3000:]
    counts = job_counts(p.out)
    tiles = 4
    # (1, jit) os1, (1, pc) A, (2, jit) os2, (2, pc) pc2, and the reference's os3
    renders = set(re.findall(r"results/office/render_(\w+)\.hdr", p.out))
    assert renders == {"A", "os1", "os2", "pc2", "os3"}
    assert counts["assemble"] == 5 and counts["render_tile"] == 5 * tiles
    assert counts["sweep_filter"] == 2 * 2 * 2 and counts["reference"] == 1


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    wd = run_ok(tmp_path_factory.mktemp("acc"), small(), "report_inputs")
    return wd


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.workflow
def test_tables(reported):
    rows = {r["name"]: r for r in read_csv(reported / RES / "accuracy.csv")}
    assert set("ABCDEF") <= set(rows) and len(rows) == 6 + 8 + 1
    for r in rows.values():
        assert all(math.isfinite(float(r[k])) and float(r[k]) >= 0
                   for k in ("rel_rmse", "rel_rmse_edges", "pu_ssim_err", "flip", "cpu_s",
                             "rays"))
    # HDR-FLIP sees what the other errors see: one ray a pixel errs more than nine
    assert 0 < float(rows["E"]["flip"]) < float(rows["B"]["flip"]) < 1
    assert float(rows["D"]["rays_per_px"]) == 9 + 1          # 3 × 3 rays + the overture's
    # a sweep point on a stage's render and filter is that stage, error for error
    assert rows["x2_jit_r0.6"]["rel_rmse"] == rows["C"]["rel_rmse"]
    # stage F is its threshold's sweep point; its rays are what its passes listed
    assert rows["F_t8"]["rel_rmse"] == rows["F"]["rel_rmse"]
    listed = sum(len((reported / RES / f"F/t8/pass{k}.list").read_text().splitlines())
                 for k in range(4))
    assert int((reported / RES / "F/t8/rays.txt").read_text()) == listed
    assert float(rows["F"]["rays"]) == listed + float(rows["A"]["rays"]) - 32 * 32
    assert 1 + 1 <= float(rows["F"]["rays_per_px"]) <= 9 + 1
    sweep = read_csv(reported / RES / "sweep/sweep.csv")
    assert len(sweep) == 9
    light = {r["setting"]: r for r in read_csv(reported / RES / "lighting.csv")}
    # each setting's errors, recomputed from its traced luminances (lighting/<setting>.json)
    # by their definitions against the converged solution's, whatever options that has
    conv = json.loads((reported / RES / "lighting/converged.json").read_text())
    n_az, n_alt = conv["grid_shape"]
    wgt = np.repeat(np.cos(np.radians(np.linspace(-60, 60, n_alt))), n_az)
    gc = np.array(conv["grid"])
    pc = np.array([conv["points"][n] for n in sorted(conv["points"])])
    for name, row in light.items():
        doc = json.loads((reported / RES / f"lighting/{name}.json").read_text())
        assert row["rtrace"] == " ".join(doc["options"]), name
        g = np.array(doc["grid"])
        p = np.array([doc["points"][n] for n in sorted(conv["points"])])
        want = {"grid_rel_rmse": math.sqrt((wgt * (g - gc) ** 2).sum() / wgt.sum())
                / ((wgt * gc).sum() / wgt.sum()),
                "grid_bias": (wgt * g).sum() / (wgt * gc).sum() - 1,
                "points_rel_rmse": math.sqrt(((p - pc) ** 2).mean()) / pc.mean()}
        for key, value in want.items():
            assert float(row[key]) == pytest.approx(value, rel=1e-5, abs=1e-12), (name, key)
    # one job per setting: the ab rows are deep -ab without a photon map, "deep" the path
    # tracing that checks "converged"
    assert set(light) == {"base", "ab1", "ab2", "ad64", "aa0.3", "pm20000_bw50", "deep",
                          "converged"}
    pm = light["pm20000_bw50"]
    assert (pm["method"], pm["photons"], pm["bandwidth"]) == ("photon_map", "20000", "50")
    assert float(pm["mkpmap_cpu_s"]) > 0 and "-ap " in pm["rtrace"] and "-ab 1 " in pm["rtrace"]
    assert float(pm["cpu_total_s"]) == pytest.approx(
        float(pm["rtrace_cpu_s"]) + float(pm["mkpmap_cpu_s"]), rel=1e-5)
    assert light["deep"]["method"] == "ambient" and "-aa 0 " in light["deep"]["rtrace"]
    assert light["base"]["rtrace"].split().count("-ab") == 1
    ab1 = light["ab1"]
    # fewer bounces than converged: darker (a bounce missing), and so a larger error
    assert float(ab1["grid_bias"]) < float(light["ab2"]["grid_bias"]) < 0
    assert float(ab1["grid_rel_rmse"]) > float(light["ab2"]["grid_rel_rmse"]) > 0


@pytest.mark.workflow
def test_costs_are_the_jobs_exact_cpu_times(reported):
    """cpu_s of a stage = user + system time (bash's `time` of each job's pipeline) of the
    photon map, the overture, every tile of its render and its filter, summed from the CPU
    files."""
    cpu = reported / RES / "cpu"

    def job(name: str) -> float:
        wall, user, system = map(float, (cpu / f"{name}.txt").read_text().split())
        assert wall > 0 and user >= 0 and system >= 0
        return user + system

    rows = {r["name"]: r for r in read_csv(reported / RES / "accuracy.csv")}
    tiles = sorted(p.stem for p in cpu.glob("render_os3_*.txt"))
    assert len(tiles) == 4, tiles
    # the photon map's CPU file: "0 0 0" when the plan has none (this tiny run pins -ab)
    pm_wall, pm_user, pm_sys = map(float, (cpu / "pmap_calibrated.txt").read_text().split())
    assert (pm_wall, pm_user, pm_sys) == (0, 0, 0)
    render = pm_user + pm_sys + job("overture") + sum(job(t) for t in tiles)
    assert render > 0
    assert float(rows["D"]["render_cpu_s"]) == pytest.approx(render, rel=1e-9, abs=1e-9)
    assert float(rows["D"]["cpu_s"]) == pytest.approx(render + job("filter_D"), abs=1e-9)
    assert float(rows["x2_jit_r0.6"]["filter_cpu_s"]) == pytest.approx(
        job("sweep_x2_jit_r0.6"), abs=1e-9)


@pytest.mark.workflow
def test_a_new_radius_never_rerenders(reported):
    cfg = small(sweep={"radii": [0.5, 0.55, 0.6]})
    p = smk(reported, cfg, "sweep", extra=("-n",))
    assert p.returncode == 0, p.out[-3000:]
    counts = job_counts(p.out)
    assert counts.get("sweep_filter") == 4 and "render_tile" not in counts \
        and "assemble" not in counts, counts


@pytest.mark.workflow
def test_report_has_the_plots(reported):
    res = reported / RES
    for name in ("accuracy.png", "lighting.png", "figure8.png", "preview/E.png"):
        assert (res / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    p = smk(reported, small(), "report_inputs",
            extra=("--report", str(reported / "report.html")))
    assert p.returncode == 0, p.out[-3000:]
    html = (reported / "report.html").read_text(errors="replace")
    for name in ("accuracy.png", "lighting.png", "figure8.png", "validation.csv",
                 "timings.csv", "glare.png", "glare_sources.png"):
        assert name in html, name


@pytest.mark.workflow
def test_report_renders_in_chromium(reported):
    """The report as a reader opens it: Snakemake's page renders in Chromium without a
    script error, and each study's figure opens from its category (Results > Accuracy >
    error vs CPU time, Results > Lighting > lighting error vs CPU time, Results > Glare >
    both glare figures) as a picture."""
    from test_viewer import chromium
    sync_api = pytest.importorskip("playwright.sync_api")
    report = reported / "report.html"
    if not report.exists():
        p = smk(reported, small(), "report_inputs", extra=("--report", str(report)))
        assert p.returncode == 0, p.out[-3000:]
    shown = {}
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=chromium(), headless=True)
        page = b.new_page(viewport={"width": 1200, "height": 900})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(report.as_uri())
        page.wait_for_timeout(1500)
        for category, caption, name in (("Accuracy", "error vs CPU time", "accuracy.png"),
                                        ("Lighting", "lighting error vs CPU time",
                                         "lighting.png"),
                                        ("Glare", "DGP and Ev by gaze direction",
                                         "glare.png"),
                                        ("Glare", "Where the glare sources lie",
                                         "glare_sources.png")):
            page.get_by_text("Results", exact=True).first.click()
            page.get_by_text(category, exact=True).first.click()
            row = page.locator("tr").filter(has_text=caption).first
            row.locator("a").first.click()                    # the eye: show the figure
            found = f"Array.from(document.images).filter(i => i.src.startsWith(" \
                    f"'data:image/png;charset=utf8;filename={name};'))"
            page.wait_for_function(f"{found}.some(i => i.naturalWidth > 0)", timeout=10000)
            shown[name] = page.evaluate(f"{found}.map(i => [i.naturalWidth, i.naturalHeight])")
        b.close()
    assert errors == [], errors
    for name, sizes in shown.items():
        assert sizes and all(w > 300 and h > 200 for w, h in sizes), (name, sizes)


def test_lighting_overrides_replace_options_in_place():
    from radpano.lighting import override
    opts = ["-ab", "2", "-u-", "-av", "0", "0", "0", "-lr", "-10"]
    assert override(opts, {"ab": 8, "u": True, "aa": 0.05}) == \
        ["-ab", "8", "-av", "0", "0", "0", "-lr", "-10", "-u+", "-aa", "0.05"]
    with pytest.raises(ValueError):
        override(["2", "-ab"], {})
