"""The viewer's light groups (issue 31): the manifest's "lighting" as radpano.viewer.build
writes it, and the page composing the groups on the GPU in headless Chromium (SwiftShader
WebGL, as test_viewer), under its dimmers, CCT sliders and presets, on screen and in an
emulated Quest 3 (iwer), with its log on the console and through the server.

The panorama (64 × 64, over-under): three groups, each a linear picture. "ceiling" lights
the columns left of centre (it is seen in the left half of the canvas looking ahead),
"desk" the columns right of centre, with EXPOSURE=0.5 in its header; "accent" (mixed
colours, not recolourable) a little everywhere, a red and a blue patch in it. Every pixel
has some of every group and differs from its neighbours, so a factor or a pixel off shows.
No Snakemake: the pictures are written here with Radiance's pvalue."""
from __future__ import annotations

import json
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, read_hdr, write_hdr
from pictures import canvas_rgb
from radpano import hdrio, viewer, viewer_browser, viewer_serve

W, H = 64, 64
NODE_MODULES = ROOT / "viewer" / "node_modules"
IWER = NODE_MODULES / "iwer" / "build" / "iwer.js"
GAMMA = 2.2
EXPOSURES = {"ceiling": 1.0, "desk": 0.5, "accent": 1.0}
TABLE = viewer.cct_table()


def unit(rgb) -> list[float]:
    rgb = np.asarray(rgb, float)
    return (rgb / (rgb @ hdrio.LUM_WEIGHTS)).tolist()


def table_rgb(k: float) -> list[float]:
    """The CCT table's RGB at k, by numpy's interpolation (not the code under test)."""
    ks = TABLE["min_k"] + TABLE["step_k"] * np.arange(len(TABLE["rgb"]))
    tab = np.asarray(TABLE["rgb"])
    return [float(np.interp(k, ks, tab[:, c])) for c in range(3)]


NOMINAL = {"ceiling": table_rgb(4000), "desk": unit([1.15, 0.98, 0.72]), "accent": unit([1, 1, 1])}
NOMINAL_K = {"ceiling": 4000, "desk": 3200, "accent": None}
PRESETS = {
    "nominal": {g: {"dim": 1.0, "rgb": NOMINAL[g], "cct_k": NOMINAL_K[g]} for g in NOMINAL},
    "evening": {"ceiling": {"dim": 0.3, "rgb": table_rgb(2700), "cct_k": 2700},
                "desk": {"dim": 0.8, "rgb": unit([1.3, 0.95, 0.6]), "cct_k": None}},
    "work": {"ceiling": {"dim": 1.0, "rgb": table_rgb(5000), "cct_k": 5000},
             "desk": {"dim": 0.5, "rgb": NOMINAL["desk"], "cct_k": 3200},
             "accent": {"dim": 0.6, "rgb": NOMINAL["accent"], "cct_k": None}},
}


def group_cd() -> dict[str, np.ndarray]:
    """Each group's picture in cd/m² per channel (its nominal colour), H×W×3."""
    col = np.arange(W)[None, :]
    row = np.arange(H)[:, None] % (H // 2)
    ripple = 1 + 0.2 * np.sin(0.7 * col + 0.3 * row)            # no two neighbours alike
    left = np.exp(-((col - 22) / 7.0) ** 2) + 0.05               # left of the centre (31.5)
    right = np.exp(-((col - 41) / 7.0) ** 2) + 0.05
    wave = 1 + 0.2 * np.sin(0.5 * col - 0.4 * np.arange(H)[:, None])   # the eyes differ
    out = {"ceiling": 80 * left * ripple, "desk": 70 * right * wave}
    out = {g: v[..., None] * np.asarray(NOMINAL[g]) for g, v in out.items()}
    acc = np.ones((H, W, 3)) * 3.0 * (1 + 0.1 * np.cos(0.5 * col + row))[..., None]
    acc[8:14, 10:16] = (9.0, 1.0, 0.5)                           # red
    acc[40:46, 44:50] = (0.5, 1.0, 9.0)                          # blue
    out["accent"] = acc
    return out


def stored(cd: np.ndarray, exposure: float) -> np.ndarray:
    return cd / hdrio.EFFICACY * exposure


def python_compose(pics: dict[str, np.ndarray], state: dict) -> np.ndarray:
    """cd/m² per channel of a state {group: {dim, rgb}}, from the stored pictures as Radiance
    decodes them, written out here from the contract (not radpano.viewer.compose)."""
    out = np.zeros((H, W, 3))
    for g, pic in pics.items():
        s = state.get(g)
        if s is None:
            continue
        out += s["dim"] * np.asarray(s["rgb"]) / np.asarray(NOMINAL[g]) * pic \
            * hdrio.EFFICACY / EXPOSURES[g]
    return out


def white(cd: np.ndarray) -> float:
    """A plain device mapping with its own exposure: white at 1.2 × the 99th percentile of
    the preset's luminance (so each preset's stage T has its own slope, 1 / white)."""
    return 1.2 * float(np.percentile(cd @ hdrio.LUM_WEIGHTS, 99))


def device_png(cd: np.ndarray, path: Path) -> None:
    from PIL import Image
    shown = np.clip(cd / white(cd), 0, 1) ** (1 / GAMMA)
    Image.fromarray((shown * 255 + 0.5).astype(np.uint8)).save(path)


@pytest.fixture(scope="module")
def built(tmp_path_factory, rad_env):
    """The viewer folder with lighting, built from the synthetic groups (not served)."""
    if not (NODE_MODULES / "three").is_dir():
        pytest.fail("viewer/node_modules is missing: run `npm ci` in viewer/ (make test does)")
    src = tmp_path_factory.mktemp("lighting-src")
    cds = group_cd()
    for g, cd in cds.items():
        exp = EXPOSURES[g]
        write_hdr(src / f"{g}.hdr", stored(cd, exp), rad_env,
                  [f"EXPOSURE={exp:g}"] if exp != 1 else None)
    pics = {g: read_hdr(src / f"{g}.hdr", rad_env) for g in cds}      # as stored, decoded
    presets = []
    for name, state in PRESETS.items():
        cd = python_compose(pics, state)
        write_hdr(src / f"{name}.hdr", cd / hdrio.EFFICACY, rad_env)
        device_png(cd, src / f"{name}.png")
        presets.append({"name": name, "groups": state, "device_png": src / f"{name}.png",
                        "linear": src / f"{name}.hdr"})
    stages = {"E": src / "nominal.hdr"}
    lighting = {
        "stage": "E",
        "groups": [{"name": g, "picture": src / f"{g}.hdr", "nominal_rgb": NOMINAL[g],
                    "nominal_cct_k": NOMINAL_K[g], "recolourable": g != "accent"} for g in cds],
        "presets": presets, "reference_preset": "nominal", "cct_table": TABLE,
    }
    out = tmp_path_factory.mktemp("lighting-site") / "viewer"
    manifest = viewer.build(out, stages, src / "nominal.png", "E", GAMMA, "lighting test", rad_env,
                            lighting=lighting)
    plain = tmp_path_factory.mktemp("plain-site") / "viewer"
    plain_manifest = viewer.build(plain, stages, src / "nominal.png", "E", GAMMA,
                                  "lighting test", rad_env)
    return {"dir": out, "plain": plain, "manifest": manifest, "plain_manifest": plain_manifest,
            "pics": pics, "src": src, "env": rad_env, "input": lighting}


@pytest.fixture(scope="module")
def site(built):
    with viewer_serve.serving(built["dir"]) as url:
        yield {**built, "url": url}


def open_lighting(browser, url: str, query: str = "", **kw):
    page = viewer_browser.open_page(browser, url + "?stage=lighting" + query, **kw)
    page.wait_for_function("window.radpano.state.stage === 'lighting'")
    return page


def state_of(page) -> dict:
    return page.evaluate("window.radpano.lighting.describe()")


def js_state(d: dict) -> dict:
    """describe()'s groups as python_compose's state."""
    return {g["name"]: {"dim": g["dim"], "rgb": g["rgb"]} for g in d["groups"]}


# ---------------------------------------------------------------- the manifest
def test_build_writes_the_lighting_manifest(built):
    m, d, env = built["manifest"], built["dir"], built["env"]
    light = m["lighting"]
    assert sorted(light) == ["cct_table", "groups", "log", "presets", "reference_exposure",
                             "reference_preset", "stage"]
    assert light["stage"] == "E" and light["log"] is True and light["reference_preset"] == "nominal"
    assert [g["name"] for g in light["groups"]] == ["ceiling", "desk", "accent"]
    for g in light["groups"]:
        assert sorted(g) == ["exposure", "file", "name", "nominal_cct_k", "nominal_rgb",
                             "recolourable"]
        assert g["file"] == f"groups/{g['name']}.hdr"
        # linked (or copied) byte for byte, EXPOSURE from the header
        assert (d / g["file"]).read_bytes() == (built["src"] / f"{g['name']}.hdr").read_bytes()
        assert g["exposure"] == EXPOSURES[g["name"]]
        assert g["nominal_rgb"] == NOMINAL[g["name"]]
        assert g["recolourable"] == (g["name"] != "accent")
    assert light["groups"][2]["nominal_cct_k"] is None
    for p in light["presets"]:
        assert sorted(p) == ["device_png", "exposure", "groups", "name"]
        assert p["device_png"] == f"presets/{p['name']}.png"
        assert (d / p["device_png"]).read_bytes() == (built["src"] / f"{p['name']}.png").read_bytes()
        from PIL import Image
        with Image.open(built["src"] / f"{p['name']}.png") as im:
            dev = np.asarray(im.convert("RGB"))
        k = viewer.device_exposure(dev, hdrio.read_cd(built["src"] / f"{p['name']}.hdr", env), GAMMA)
        assert p["exposure"] == k
        # the device mapping here is cd / white then gamma: its slope is 1 / white
        cd = hdrio.read_cd(built["src"] / f"{p['name']}.hdr", env)
        assert p["exposure"] == pytest.approx(1 / white(cd), rel=0.02)
        assert p["groups"] == {g: {"dim": s["dim"], "rgb": s["rgb"], "cct_k": s["cct_k"]}
                               for g, s in PRESETS[p["name"]].items()}
    assert light["reference_exposure"] == light["presets"][0]["exposure"]
    assert light["cct_table"] == TABLE and len(TABLE["rgb"]) == 381
    assert json.loads((d / "viewer.json").read_text()) == m
    # without lighting: no key, no folders, the rest the same
    plain = built["plain_manifest"]
    assert "lighting" not in plain and not (built["plain"] / "groups").exists()
    assert {k: v for k, v in m.items() if k != "lighting"} == plain
    assert (built["plain"] / "viewer.json").read_text() == json.dumps(plain, indent=1) + "\n"


def test_cct_table_and_interpolation():
    # unit luminance, warm to cool, and the table's entries themselves at its steps
    for rgb in TABLE["rgb"][::40]:
        assert np.asarray(rgb) @ hdrio.LUM_WEIGHTS == pytest.approx(1, abs=1e-9)
    assert TABLE["rgb"][0][0] > TABLE["rgb"][0][2] and TABLE["rgb"][-1][0] < TABLE["rgb"][-1][2]
    assert viewer.cct_rgb(TABLE, 2700) == TABLE["rgb"][0]
    assert viewer.cct_rgb(TABLE, 6500) == TABLE["rgb"][-1]
    assert viewer.cct_rgb(TABLE, 9000) == TABLE["rgb"][-1] and viewer.cct_rgb(TABLE, 100) == TABLE["rgb"][0]
    for k in (2700, 3333.3, 4005, 6495.5):
        assert viewer.cct_rgb(TABLE, k) == pytest.approx(table_rgb(k), rel=1e-12)


def test_build_refuses_bad_lighting(built, tmp_path):
    bad = dict(built["input"])
    bad["presets"] = [dict(bad["presets"][0], groups={"nobody": {"dim": 1, "rgb": [1, 1, 1]}})]
    with pytest.raises(ValueError, match="nobody"):
        viewer.lighting_manifest(tmp_path, bad, GAMMA, built["env"], (W, H), "E")
    bad = dict(built["input"], groups=built["input"]["groups"][:1] * 2)
    with pytest.raises(ValueError, match="twice"):
        viewer.lighting_manifest(tmp_path, bad, GAMMA, built["env"], (W, H), "E")
    with pytest.raises(ValueError, match="32x32"):
        viewer.lighting_manifest(tmp_path, built["input"], GAMMA, built["env"], (32, 32), "E")


def test_python_compose_is_the_contract(built):
    light = built["manifest"]["lighting"]
    stored_pics = [built["pics"][g["name"]] for g in light["groups"]]
    for name, state in PRESETS.items():
        assert np.allclose(viewer.compose(light, stored_pics, state),
                           python_compose(built["pics"], state), rtol=1e-13, atol=0)


# ---------------------------------------------------------------- the page
PIXELS = [(5, 3), (22, 10), (31, 16), (41, 20), (12, 10), (47, 42), (0, 63), (63, 33), (33, 50)]


def check_probe(page, pics, where: str) -> None:
    """The probe's CPU composition and the shader's read back at PIXELS against Python's."""
    want = python_compose(pics, js_state(state_of(page)))
    for col, row in PIXELS:
        cpu = page.evaluate(f"window.radpano.lighting.composedAt({col}, {row})")
        gpu = page.evaluate(f"window.radpano.lighting.gpuComposedAt({col}, {row})")
        assert cpu == pytest.approx(want[row, col], rel=1e-9), (where, col, row, cpu, want[row, col])
        assert gpu == pytest.approx(want[row, col], rel=1e-5), (where, col, row, gpu, want[row, col])


def test_probe_reads_the_composition_python_computes(site, browser):
    page = open_lighting(browser, site["url"])
    pics, lt = site["pics"], "window.radpano.lighting"
    assert state_of(page)["preset"] == "nominal"
    check_probe(page, pics, "nominal")
    for name in ("evening", "work"):
        page.evaluate(f"{lt}.applyPreset('{name}')")
        check_probe(page, pics, name)
    # a custom state: a dimmer between steps, a CCT between the table's entries
    page.evaluate(f"{lt}.setDim(0, 0.37); {lt}.setCCT(0, 3333.3); {lt}.setCCT(1, 6012.5); {lt}.setDim(2, 0.9)")
    d = state_of(page)
    assert d["preset"] == "custom" and d["groups"][0]["cct_k"] == 3333.3
    # the page's interpolation is Python's to the last bit
    assert d["groups"][0]["rgb"] == viewer.cct_rgb(TABLE, 3333.3)
    assert d["groups"][1]["rgb"] == viewer.cct_rgb(TABLE, 6012.5)
    assert d["groups"][0]["rgb"] == pytest.approx(table_rgb(3333.3), rel=1e-12)
    check_probe(page, pics, "custom")
    # and the pointer's reading, in both eyes, is the composed luminance of its pixel
    want = python_compose(pics, js_state(d)) @ hdrio.LUM_WEIGHTS
    box = page.locator("#view").bounding_box()
    for eye in ("0", "1"):
        page.select_option("#eye", eye)
        for fx, fy in ((0.5, 0.5), (0.3, 0.6), (0.8, 0.9)):      # below the panel
            x, y = box["x"] + fx * box["width"], box["y"] + fy * box["height"]
            page.mouse.move(x, y)
            page.wait_for_timeout(30)
            p = page.evaluate(f"window.radpano.readAt({x}, {y})")
            shown = float(page.locator("#readout").get_attribute("data-cd"))
            assert (p["row"] >= H // 2) == (eye == "1")
            assert shown == pytest.approx(want[p["row"], p["col"]], rel=1e-9)
            g = page.evaluate(f"{lt}.gpuReadAt({x}, {y})")
            assert g["L"] == pytest.approx(want[p["row"], p["col"]], rel=1e-5)
    assert page.errors == [], page.errors
    page.close()


def half_means(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean RGB of the canvas's left and right thirds, round the horizon."""
    h, w, _ = img.shape
    band = img[int(h * 0.35):int(h * 0.65)]
    return band[:, : w // 3].reshape(-1, 3).mean(0), band[:, 2 * w // 3:].reshape(-1, 3).mean(0)


def bilinear(pic: np.ndarray, az: float, alt: float, eye: int) -> np.ndarray:
    """The eye's half of pic sampled bilinearly at (az, alt) degrees, as a texture with the
    columns wrapped round the seam and the rows clamped at the poles."""
    half = pic[eye * (H // 2):(eye + 1) * (H // 2)]
    gx, gy = (0.5 - az / 360.0) * W - 0.5, (0.5 - alt / 180.0) * (H // 2) - 0.5
    x0, y0 = int(np.floor(gx)), int(np.floor(gy))
    fx, fy = gx - x0, gy - y0
    def at(c, r):
        return half[min(max(r, 0), H // 2 - 1), c % W]
    top = at(x0, y0) * (1 - fx) + at(x0 + 1, y0) * fx
    bottom = at(x0, y0 + 1) * (1 - fx) + at(x0 + 1, y0 + 1) * fx
    return top * (1 - fy) + bottom * fy


def test_the_canvas_follows_the_dimmers_and_the_cct(site, browser):
    page = open_lighting(browser, site["url"])
    lt = "window.radpano.lighting"
    base = canvas_rgb(page, float)
    left0, right0 = half_means(base)
    assert left0.mean() > 40 and right0.mean() > 40, (left0, right0)
    # the ceiling (seen left of centre) off: the left darkens, the right stays
    page.evaluate(f"{lt}.setDim(0, 0)")
    page.wait_for_timeout(150)
    left1, right1 = half_means(canvas_rgb(page, float))
    assert left1.mean() < 0.6 * left0.mean(), (left0, left1)
    assert abs(right1.mean() - right0.mean()) < 0.1 * right0.mean(), (right0, right1)
    # the ceiling back at full, warm then cool: red over blue falls on the left
    page.evaluate(f"{lt}.setDim(0, 1); {lt}.setCCT(0, 2700)")
    page.wait_for_timeout(150)
    warm, _ = half_means(canvas_rgb(page, float))
    page.evaluate(f"{lt}.setCCT(0, 6500)")
    page.wait_for_timeout(150)
    cool, right2 = half_means(canvas_rgb(page, float))
    assert warm[0] / warm[2] > 1.15 * cool[0] / cool[2], (warm, cool)
    assert abs(right2.mean() - right0.mean()) < 0.1 * right0.mean()
    # each displayed pixel is the composition, filtered bilinearly at the pixel's direction,
    # through the display mapping (the reference exposure, gamma): to the output's rounding
    want = python_compose(site["pics"], js_state(state_of(page)))
    k = site["manifest"]["lighting"]["reference_exposure"]
    for eye in ("0", "1"):
        page.select_option("#eye", eye)
        page.evaluate("Object.assign(window.radpano.state, {yaw: 25, pitch: 20})")
        page.wait_for_timeout(150)
        img = canvas_rgb(page, float)
        over = [page.locator(sel).bounding_box() for sel in ("#bar", "#lighting", "#readout")]
        diffs = []
        for x in range(20, 640, 45):
            for y in range(20, 400, 40):
                if any(b["x"] - 2 <= x <= b["x"] + b["width"] + 2 and
                       b["y"] - 2 <= y <= b["y"] + b["height"] + 2 for b in over):
                    continue                         # the controls over the canvas
                p = page.evaluate(f"window.radpano.readAt({x + 0.5}, {y + 0.5})")
                disp = 255 * np.clip(bilinear(want, p["az"], p["alt"], int(eye)) * k, 0, 1) ** (1 / GAMMA)
                diffs.append(np.abs(img[y, x] - disp).max())
        # (the 8-bit output's rounding: half a level, and a little for float32)
        assert len(diffs) > 80 and max(diffs) < 1.0, (eye, len(diffs), max(diffs))
    assert page.errors == [], page.errors
    page.close()


def test_presets_set_the_sliders_and_the_name(site, browser):
    page = open_lighting(browser, site["url"])
    assert page.locator("#lighting").is_visible()
    assert page.locator("#preset-name").text_content() == "nominal"
    assert "mapping: reference (nominal)" in page.locator("#mapping").text_content()
    page.select_option("#preset", "evening")
    page.wait_for_timeout(50)
    assert page.locator("#preset-name").text_content() == "evening"
    rows = page.locator("#groups .group")
    assert rows.count() == 3
    dims = [rows.nth(i).locator(".dim").input_value() for i in range(3)]
    assert dims == ["30", "80", "0"]                        # accent left out: off
    assert rows.nth(0).locator(".cct").input_value() == "2700"
    assert rows.nth(1).locator(".cctv").text_content() == "preset colour"
    assert rows.nth(2).locator(".cct").is_disabled()
    assert not rows.nth(0).locator(".cct").is_disabled()
    assert [g["dim"] for g in state_of(page)["groups"]] == [0.3, 0.8, 0]
    # the evening at the reference mapping is darker than at its own (a dimmer scene looks
    # dimmer at absolute luminance); own mapping says so
    ref = canvas_rgb(page, float).mean()
    page.click("#own")
    page.wait_for_timeout(150)
    assert page.locator("#mapping").text_content() == "mapping: own (preset evening)"
    own = canvas_rgb(page, float).mean()
    k = {p["name"]: p["exposure"] for p in site["manifest"]["lighting"]["presets"]}
    assert k["evening"] > 1.3 * k["nominal"]
    assert own > ref + 10, (ref, own)
    # a slider moved: custom, and own mapping falls back to the reference, saying so
    rows.nth(1).locator(".dim").fill("55")
    page.wait_for_timeout(50)
    assert page.locator("#preset-name").text_content() == "custom"
    assert state_of(page)["groups"][1]["dim"] == 0.55
    assert "reference (nominal)" in page.locator("#mapping").text_content()
    assert "needs a preset" in page.locator("#mapping").text_content()
    rows.nth(0).locator(".cct").fill("5000")
    page.wait_for_timeout(50)
    assert state_of(page)["groups"][0]["rgb"] == viewer.cct_rgb(TABLE, 5000)
    assert rows.nth(0).locator(".cctv").text_content() == "5000 K"
    # a ?preset= opens with it; the other stages still work beside the lighting mode
    page2 = open_lighting(browser, site["url"], "&preset=work")
    assert state_of(page2)["preset"] == "work"
    page2.click("#stages button[data-stage='T']")
    page2.wait_for_function("window.radpano.state.stage === 'T'")
    assert not page2.locator("#lighting").is_visible()
    assert page.errors == [] and page2.errors == [], (page.errors, page2.errors)
    page.close()
    page2.close()


def test_tiled_lighting_is_the_same(site, browser):
    """Group textures cut into tiles (?maxtex=20: 4 x 2 tiles an eye) show and read the
    same as one texture each."""
    one = open_lighting(browser, site["url"], "&preset=work")
    tiled = open_lighting(browser, site["url"], "&preset=work&maxtex=20")
    assert tiled.evaluate("window.radpano.tiles") == {"limit": 20, "nx": 4, "ny": 2}
    for page in (one, tiled):
        page.select_option("#eye", "sbs")
    for yaw, pitch in ((0, 0), (180, 0), (70, 40), (-20, -80)):
        shots = []
        for page in (one, tiled):
            page.evaluate(f"Object.assign(window.radpano.state, {{yaw: {yaw}, pitch: {pitch}}})")
            page.wait_for_timeout(120)
            shots.append(canvas_rgb(page, float))
        assert np.abs(shots[0] - shots[1]).max() <= 3, (yaw, pitch)
    for col, row in PIXELS:
        a = tiled.evaluate(f"window.radpano.lighting.gpuComposedAt({col}, {row})")
        b = one.evaluate(f"window.radpano.lighting.gpuComposedAt({col}, {row})")
        assert a == b
    assert one.errors == [] and tiled.errors == []
    one.close()
    tiled.close()


# ---------------------------------------------------------------- in the headset
EMULATE = """
(() => {
  %s
  const device = new IWER.XRDevice(IWER.metaQuest3, { stereoEnabled: true });
  device.installRuntime({ forceInstall: true });
  window.__xrdevice = device;
})();
"""


def test_headset_controls_move_the_lighting(site, browser):
    if not IWER.is_file():
        pytest.fail(f"{IWER} is missing: run `npm ci` in viewer/ (make test does)")
    page = open_lighting(browser, site["url"], "&preset=evening&layers=0",
                         init_script=EMULATE % IWER.read_text(), size=(800, 400))
    page.evaluate("window.radpano.enterVR()")
    page.wait_for_function("window.radpano.xrPanel !== undefined", timeout=20000)
    lines = page.evaluate("window.radpano.xrPanel")
    assert lines[0] == "group 1/3: ceiling" and lines[1].startswith("dim 30 %") and "2700 K" in lines[1]
    assert lines[2] == "preset: evening"
    right = "window.__xrdevice.controllers.right"
    # thumbstick up: the selected group's dimmer rises; down: it falls
    dim = "window.radpano.lighting.describe().groups"
    page.evaluate(f"{right}.updateAxes('thumbstick', 0, -1)")
    page.wait_for_function(f"{dim}[0].dim > 0.45", timeout=10000)   # SwiftShader's frames are slow
    page.evaluate(f"{right}.updateAxes('thumbstick', 0, 0)")
    page.wait_for_timeout(200)
    d = state_of(page)
    assert d["groups"][0]["dim"] > 0.45 and d["groups"][1]["dim"] == 0.8, d
    assert d["preset"] == "custom"
    up = d["groups"][0]["dim"]
    page.evaluate(f"{right}.updateAxes('thumbstick', 0, 0.8)")
    page.wait_for_function(f"{dim}[0].dim < {up - 0.1}", timeout=10000)
    page.evaluate(f"{right}.updateAxes('thumbstick', 0, 0)")
    page.wait_for_timeout(200)
    assert state_of(page)["groups"][0]["dim"] < up - 0.05
    assert page.evaluate("window.radpano.xrPanel")[2] == "preset: custom"

    def press(button: str, hand: str = "right") -> None:
        c = f"window.__xrdevice.controllers.{hand}"
        page.evaluate(f"{c}.updateButtonValue('{button}', 1)")
        page.wait_for_timeout(150)
        page.evaluate(f"{c}.updateButtonValue('{button}', 0)")
        page.wait_for_timeout(150)

    press("a-button")                                       # A: the next group
    assert state_of(page)["sel"] == 1
    assert page.evaluate("window.radpano.xrPanel")[0] == "group 2/3: desk"
    page.evaluate(f"{right}.updateAxes('thumbstick', 0, 1)")  # down: the desk's dimmer
    page.wait_for_function(f"{dim}[1].dim < 0.7", timeout=10000)
    page.evaluate(f"{right}.updateAxes('thumbstick', 0, 0)")
    page.wait_for_timeout(200)
    assert state_of(page)["groups"][1]["dim"] < 0.7 and state_of(page)["groups"][0]["dim"] < up - 0.1
    press("x-button", "left")                               # X: the next group too
    assert state_of(page)["sel"] == 2
    assert "mixed colour" in page.evaluate("window.radpano.xrPanel")[1]
    press("b-button")                                       # B: presets, from custom: the first
    assert state_of(page)["preset"] == "nominal"
    press("b-button")
    assert state_of(page)["preset"] == "evening"
    assert page.evaluate("window.radpano.xrPanel")[2] == "preset: evening"
    press("y-button", "left")
    assert state_of(page)["preset"] == "work"
    assert [g["dim"] for g in state_of(page)["groups"]] == [1.0, 0.5, 0.6]
    # every input logged, as from the headset
    xr = [r for r in page.logs if r["source"] == "xr"]
    events = [r["event"] for r in xr]
    assert events.count("group") == 2 and events.count("preset") == 3 and "dim" in events
    assert [r["preset"] for r in xr if r["event"] == "preset"] == ["nominal", "evening", "work"]
    assert page.errors == [], page.errors
    page.close()


# ---------------------------------------------------------------- the log
KEYS = ["cct_k", "dim", "event", "group", "preset", "source", "t_iso", "t_ms"]


def changes(page) -> None:
    lt = "window.radpano.lighting"
    rows = page.locator("#groups .group")
    rows.nth(0).locator(".dim").fill("40")
    rows.nth(1).locator(".cct").fill("5200")
    page.select_option("#preset", "work")
    page.click("#own")
    page.evaluate(f"{lt}.selectGroup(1, 'ui')")
    page.wait_for_timeout(300)


def test_log_on_the_console_and_in_the_servers_file(built, browser, tmp_path):
    log = tmp_path / "log.jsonl"
    log.touch()
    with viewer_serve.serving(built["dir"], log) as url:
        page = open_lighting(browser, url)
        assert page.evaluate("window.radpano.logSink.post") is True
        changes(page)
        recs = page.logs
        assert [r["event"] for r in recs] == ["dim", "cct", "preset", "mapping:own", "group"]
        assert all(sorted(r) == KEYS and r["source"] == "ui" for r in recs)
        assert recs[0]["group"] == "ceiling" and recs[0]["dim"] == 0.4 and recs[0]["preset"] == "custom"
        assert recs[1]["group"] == "desk" and recs[1]["cct_k"] == 5200
        assert recs[2]["preset"] == "work" and recs[2]["group"] is None
        assert recs[4]["group"] == "desk" and recs[4]["dim"] == 0.5
        assert all(a["t_ms"] < b["t_ms"] for a, b in zip(recs, recs[1:]))
        deadline = time.time() + 5
        while len(log.read_text().splitlines()) < len(recs) and time.time() < deadline:
            time.sleep(0.05)
        lines = [json.loads(s) for s in log.read_text().splitlines()]
        assert len(lines) == len(recs)
        by_t = sorted(lines, key=lambda r: r["t_ms"])
        for got, sent in zip(by_t, recs):
            assert {k: got[k] for k in KEYS} == sent
            assert got["t_server_iso"].endswith("Z") and got["t_server_unix"] > 1.6e9
        assert page.errors == [], page.errors
        page.close()
        # what the server refuses
        def post(body: bytes, path: str = "log", u: str = url) -> int:
            req = urllib.request.Request(u + path, data=body, method="POST",
                                         headers={"Content-Type": "application/json"})
            try:
                return urllib.request.urlopen(req, timeout=5).status
            except urllib.error.HTTPError as e:
                return e.code
        assert post(b"not json") == 400
        assert post(b"[1, 2]") == 400
        assert post(b"\xff\xfe") == 400
        assert post(json.dumps({"pad": "x" * 5000}).encode()) == 413
        assert post(b'{"ok": 1}', "elsewhere") == 404
        assert post(b'{"ok": 1}') == 204
        assert len(log.read_text().splitlines()) == len(recs) + 1


def test_without_a_log_the_page_posts_nothing_and_stops_after_a_failure(site, browser):
    # a server without --log: no header, no POST (so no failed request), console lines only
    page = open_lighting(browser, site["url"])
    posts = []
    page.on("request", lambda r: posts.append(r.url) if r.method == "POST" else None)
    assert page.evaluate("window.radpano.logSink.post") is False
    changes(page)
    assert len(page.logs) == 5 and posts == []
    assert page.errors == [], page.errors
    page.close()
    # one that offers the log but fails: one POST, then none
    page = open_lighting(browser, site["url"])
    page.evaluate("window.radpano.logSink.post = true")
    page.route("**/log", lambda route: route.fulfill(status=404, body="no"))
    posts = []
    page.on("request", lambda r: posts.append(r.url) if r.method == "POST" else None)
    page.evaluate("window.radpano.lighting.setDim(0, 0.2, 'ui')")
    page.wait_for_timeout(300)
    changes(page)
    assert len(posts) == 1 and page.evaluate("window.radpano.logSink") == {"post": False, "sent": 1, "failed": 1}
    assert len(page.logs) == 6
    assert [e for e in page.errors if "404" not in e] == [], page.errors
    page.close()
    # and that server answers a POST with 404
    req = urllib.request.Request(site["url"] + "log", data=b"{}", method="POST")
    with pytest.raises(urllib.error.HTTPError) as exc:
        urllib.request.urlopen(req, timeout=5)
    assert exc.value.code == 404


def test_serve_log_option_appends_posts(built, tmp_path):
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log = tmp_path / "sub" / "study.jsonl"
    p = subprocess.Popen([sys.executable, str(ROOT / "bin" / "serve"), str(built["dir"]),
                          "--port", str(port), "--log", str(log)], stdout=subprocess.PIPE,
                         stderr=subprocess.DEVNULL, text=True)
    try:
        deadline = time.time() + 10
        while True:
            try:
                res = urllib.request.urlopen(f"http://127.0.0.1:{port}/viewer.json", timeout=2)
                break
            except OSError:
                assert time.time() < deadline, "the server did not answer"
                time.sleep(0.1)
        assert res.headers["X-Radpano-Log"] == "log"
        req = urllib.request.Request(f"http://127.0.0.1:{port}/log", method="POST",
                                     data=json.dumps({"event": "dim", "dim": 0.5}).encode())
        assert urllib.request.urlopen(req, timeout=5).status == 204
        rec = json.loads(log.read_text())
        assert rec["event"] == "dim" and rec["dim"] == 0.5 and "t_server_iso" in rec
    finally:
        p.terminate()
        p.wait(10)


# ---------------------------------------------------------------- screenshots
@pytest.mark.browser               # Chromium, in bin/viewer-shot's process
def test_viewer_shot_takes_a_preset(built, tmp_path):
    if viewer_browser.find_chromium() is None:
        pytest.skip("chromium is missing")
    pytest.importorskip("playwright.sync_api")
    from PIL import Image
    shots = {}
    for preset in ("nominal", "evening"):
        out = tmp_path / f"{preset}.png"
        p = subprocess.run([sys.executable, str(ROOT / "bin" / "viewer-shot"), str(built["dir"]),
                            "--preset", preset, "--out", str(out), "--size", "600x300"],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        assert f"preset {preset}" in p.stdout and "mapping: reference (nominal)" in p.stdout
        with Image.open(out) as im:
            assert im.size == (600, 300)
            shots[preset] = np.asarray(im.convert("RGB")).astype(float)
    # the evening is dimmer at the reference mapping
    assert shots["evening"][100:250].mean() < shots["nominal"][100:250].mean() - 5
    p = subprocess.run([sys.executable, str(ROOT / "bin" / "viewer-shot"), str(built["dir"]),
                        "--preset", "nosuch", "--out", str(tmp_path / "x.png")],
                       capture_output=True, text=True)
    assert p.returncode == 1 and "no preset 'nosuch'" in p.stderr and "evening" in p.stderr
