"""The viewer's glare readout (the glare study's glare.json) in headless Chromium (SwiftShader
WebGL, as test_viewer): DGP and Ev for where the camera looks, interpolated between the
grid's gaze directions, and the glare sources outlined in false colour.

The pages are copies of the tiny office's viewer folder (conftest.tiny_all, copied with
wfutil.copy_run: the shared run is only read), each with a synthetic glare.json written
here and "glare": "glare.json" added to its viewer.json (the shared run may make no
glare study of its own). The table: azimuths every 15° from +X counter-clockwise at
elevation 0°, the left eye's DGP = 0.2 + 0.1 cos(az − 90°) and Ev = 1000 + 500 cos(az −
90°) lx, the right eye's 0.05 and 20 % more; the grid directions within 90° of azimuth
180° list two sources: the office's first ceiling panel seen from the viewpoint, and a
smaller one at azimuth 150°, elevation 20°. Set
RADPANO_VIEWER_SHOTS=dir to keep the screenshot (docs/viewer-glare.png is it)."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from pictures import canvas_rgb
from radpano import viewer_browser, viewer_serve
from wfutil import copy_run

pytestmark = pytest.mark.workflow          # the pages are the tiny office's (tiny_all)

NODE_MODULES = ROOT / "viewer" / "node_modules"
IWER = NODE_MODULES / "iwer" / "build" / "iwer.js"
STEP = 15.0
# the office's first ceiling panel (centre 1.025 1.55 2.995) from the viewpoint 2.75 1.55 1.2
PANEL = np.array([1.025 - 2.75, 0.0, 2.995 - 1.2])
SOURCES = [{"lum_cd_m2": 2.4e4, "omega_sr": 0.042, "direction": (PANEL / np.linalg.norm(PANEL)).tolist(),
            "ev_lx": 310.0},
           # and a smaller one off the model's XZ plane (azimuth 150°, elevation 20°)
           {"lum_cd_m2": 3.0e3, "omega_sr": 0.005, "ev_lx": 12.0,
            "direction": [math.cos(math.radians(20)) * math.cos(math.radians(150)),
                          math.cos(math.radians(20)) * math.sin(math.radians(150)),
                          math.sin(math.radians(20))]}]


def base(eye: str, az: float, el: float = 0.0) -> tuple[float, float]:
    """The table's (DGP, Ev) at a grid direction: cosines of the azimuth, the right eye's
    higher; above the horizon a little more, not linearly (so a weight swapped shows)."""
    c = math.cos(math.radians(az - 90))
    dgp, ev = 0.2 + 0.1 * c, 1000 + 500 * c
    if eye == "right":
        dgp, ev = dgp + 0.05, ev * 1.2
    return dgp + 0.1 * (el / 30) ** 2, ev + 400 * (el / 30) ** 2 + 5 * el


def glare_doc(elevations=(0.0,), forward: float = 0.0) -> dict:
    """glare.json as radpano.glare.viewer_json writes it, for the synthetic table."""
    def entry(eye, az, el):
        dgp, ev = base(eye, az, el)
        near = abs((az - 180 + 180) % 360 - 180) <= 90
        return {"azimuth_deg": az, "elevation_deg": el, "dgp": dgp, "ev_lx": ev, "ugr": 12.0,
                "dgi": 5.0, "sources": [dict(x) for x in SOURCES] if near else []}
    grid = [(i * STEP, el) for el in elevations for i in range(int(360 / STEP))]
    return {"stage": "E", "fisheye": 800, "metric": "evalglare -d", "forward_deg": forward,
            "viewpoint": [2.75, 1.55, 1.2],
            "eyes": {eye: [entry(eye, az, el) for az, el in grid] for eye in ("left", "right")}}


def expected(eye: str, az: float, el: float = 0.0, elevations=(0.0,)) -> tuple[float, float]:
    """The grid's values interpolated: linear in azimuth between the two grid azimuths
    either side (across 345° → 0°), then linear in elevation (clamped to the grid's)."""
    az = az % 360
    i = math.floor(az / STEP)
    t = (az - i * STEP) / STEP
    a0, a1 = i * STEP, ((i + 1) % int(360 / STEP)) * STEP

    def along(e):
        v0, v1 = np.array(base(eye, a0, e)), np.array(base(eye, a1, e))
        return v0 + (v1 - v0) * t
    els = sorted(elevations)
    el = min(max(el, els[0]), els[-1])
    if len(els) == 1:
        return tuple(along(els[0]))
    k = max(j for j in range(len(els) - 1) if els[j] <= el)
    s = (el - els[k]) / (els[k + 1] - els[k])
    return tuple(along(els[k]) * (1 - s) + along(els[k + 1]) * s)


@pytest.fixture(scope="module")
def office(tiny_all) -> Path:
    """The tiny office's viewer folder (read only)."""
    if not (NODE_MODULES / "three").is_dir():
        pytest.fail("viewer/node_modules is missing: run `npm ci` in viewer/ (make test does)")
    return tiny_all / "results" / "office" / "viewer"


def folder(office: Path, dst: Path, glare=None, forward: float | None = None,
           key: bool = True) -> Path:
    """A copy of the office's viewer folder with glare.json (a dict as JSON, a str as it
    is, None: no file) and the manifest's "glare" key (key) and forward_azimuth_deg."""
    out = copy_run(office, dst)
    manifest = json.loads((out / "viewer.json").read_text())
    # the shared run's own glare study (rules/glare.smk) goes: this table is the test's
    (out / "glare.json").unlink(missing_ok=True)
    manifest.pop("glare", None)
    if glare is not None:
        (out / "glare.json").write_text(glare if isinstance(glare, str) else json.dumps(glare))
    if key:
        manifest["glare"] = "glare.json"
    if forward is not None:
        manifest["forward_azimuth_deg"] = forward
    (out / "viewer.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return out


@pytest.fixture(scope="module")
def site(office, tmp_path_factory):
    out = folder(office, tmp_path_factory.mktemp("glare") / "viewer", glare_doc())
    with viewer_serve.serving(out) as url:
        yield {"url": url, "dir": out}


def keep(page, name: str) -> None:
    shots = os.environ.get("RADPANO_VIEWER_SHOTS")
    if shots:
        Path(shots).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(shots) / name))


def frames(page, n: int = 2) -> None:
    """Wait for n frames of the page's loop (rather than a time: SwiftShader's frames are
    slow on a loaded machine)."""
    page.evaluate("(n) => new Promise((done) => { const f = (k) => k ? requestAnimationFrame("
                  "() => f(k - 1)) : done(); f(n); })", n)


def marked(page, n: int) -> list:
    """Wait until n outlines are shown and drawn; they, as the page describes them."""
    page.wait_for_function(f"window.radpano.glare.marks().length === {n}", timeout=10000)
    frames(page)
    return page.evaluate("window.radpano.glare.marks()")


def look(page, yaw: float, pitch: float = 0.0) -> dict:
    """Turn the desktop view (as test_viewer does) and read the glare readout two frames on."""
    page.evaluate(f"Object.assign(window.radpano.state, {{yaw: {yaw}, pitch: {pitch}}})")
    frames(page)
    return page.evaluate("window.radpano.glare.readout")


def check(r: dict, eye: str, az: float, el: float = 0.0, elevations=(0.0,)) -> None:
    dgp, ev = expected(eye, az, el, elevations)
    assert r["eye"] == eye
    assert r["dgp"] == pytest.approx(dgp, abs=1e-3), (eye, az, el, r)
    assert r["ev_lx"] == pytest.approx(ev, rel=1e-3), (eye, az, el, r)


def page_direction(v, forward: float) -> np.ndarray:
    """A model direction (Z up) on the page (three.js: Y up, the centre column at −Z),
    the centre column facing azimuth `forward`: from the angles, not the page's code."""
    v = np.asarray(v, float)
    az = math.atan2(v[1], v[0]) - math.radians(forward)
    alt = math.asin(v[2] / np.linalg.norm(v))
    return np.array([-math.sin(az) * math.cos(alt), math.sin(alt), -math.cos(az) * math.cos(alt)])


def angle_deg(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.degrees(math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def screen_xy(d, yaw: float, pitch: float, size, fov: float = 75.0) -> tuple[float, float]:
    """Where the desktop camera (rotation order YXZ: yaw about Y, then pitch about X;
    vertical field `fov`) projects page direction d, in canvas pixels."""
    y, p = math.radians(yaw), math.radians(pitch)
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    c = (ry @ rx).T @ np.asarray(d, float)
    f = (size[1] / 2) / math.tan(math.radians(fov / 2))
    return size[0] / 2 + f * c[0] / -c[2], size[1] / 2 - f * c[1] / -c[2]


def ring_radius_px(d, rho: float, yaw: float, pitch: float, size) -> float:
    """The mean distance on screen from d's projection to the projections of the circle
    of angular radius rho (degrees) round d."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    u = np.cross(d, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    a = math.radians(rho)
    c = np.array(screen_xy(d, yaw, pitch, size))
    return float(np.mean([np.hypot(*(np.array(screen_xy(
        math.cos(a) * d + math.sin(a) * (math.cos(t) * u + math.sin(t) * v), yaw, pitch, size)) - c))
        for t in np.linspace(0, 2 * math.pi, 72, endpoint=False)]))


# ---------------------------------------------------------------- the readout
def test_readout_interpolates_the_grid_for_the_gaze(site, browser):
    page = viewer_browser.open_page(browser, site["url"])
    assert page.locator("#glare").is_visible()
    # on the grid, between grid points (a weight swapped shows at t = 0.2), across the
    # 345° → 0° seam (and from a yaw past −180° or 360°), and looking up: one elevation,
    # so azimuth alone
    for yaw, pitch in ((0, 0), (90, 0), (33, 0), (-10, 0), (350, 0), (367.5, 0), (-183, 0),
                       (200, 25), (33, -40)):
        r = look(page, yaw, pitch)
        check(r, "left", yaw % 360)
        assert r["azimuth_deg"] == pytest.approx(yaw % 360, abs=1e-6)
        text = page.locator("#glare").text_content()
        assert text.startswith(f"DGP {r['dgp']:.2f} · Ev {round(r['ev_lx'])} lx"), text
        assert "left eye" in text and f"{yaw % 360:.1f}° from +X" in text, text
    # the right eye's half shown: its own table; side by side: the left eye's
    page.select_option("#eye", "1")
    check(look(page, 33, 0), "right", 33)
    assert "right eye" in page.locator("#glare").text_content()
    page.select_option("#eye", "sbs")
    check(look(page, 140, 0), "left", 140)
    # the probe's readout is still there and still reads
    page.mouse.move(320, 250)
    page.wait_for_timeout(50)
    assert float(page.locator("#readout").get_attribute("data-cd")) > 0
    assert page.errors == [], page.errors
    page.close()


def test_forward_azimuth_turns_the_gaze_into_the_models_azimuth(office, browser, tmp_path):
    """forward_azimuth_deg 100: the centre column faces azimuth 100°, so looking ahead
    reads the table at 100°, and 'yaw' degrees to the left of it at 100 + yaw; the
    sources' outlines turn with it."""
    out = folder(office, tmp_path / "viewer", glare_doc(forward=100.0), forward=100.0)
    with viewer_serve.serving(out) as url:
        page = viewer_browser.open_page(browser, url)
        for yaw, az in ((0, 100), (-67, 33), (250, 350), (-95, 5), (170, 270)):
            r = look(page, yaw)
            assert r["azimuth_deg"] == pytest.approx(az, abs=1e-6), (yaw, r)
            check(r, "left", az)
        # the panel (azimuth 180°) is 80° to the left of the centre column
        page.click("#fc")
        page.keyboard.press("g")
        look(page, 80, 40)
        for got, src in zip(marked(page, 2), SOURCES):
            assert angle_deg(got["direction"], page_direction(src["direction"], 100)) < 1.0
        assert page.errors == [], page.errors
        page.close()


def test_elevations_are_interpolated_and_clamped(office, browser, tmp_path):
    els = (-20.0, 0.0, 30.0)
    out = folder(office, tmp_path / "viewer", glare_doc(elevations=els))
    with viewer_serve.serving(out) as url:
        page = viewer_browser.open_page(browser, url)
        for yaw, pitch in ((0, 0), (33, 10), (350, 24), (200, -7), (47, 30), (80, 60),
                           (300, -50)):
            r = look(page, yaw, pitch)
            check(r, "left", yaw % 360, pitch, els)
            assert r["elevation_deg"] == pytest.approx(pitch, abs=1e-6)
        assert page.errors == [], page.errors
        page.close()


def test_without_glare_the_page_is_as_before(office, browser, tmp_path):
    """No "glare" in the manifest (a glare.json in the folder all the same): no readout,
    no button, no hook, no fetch of glare.json, G does nothing."""
    out = folder(office, tmp_path / "viewer", glare_doc(), key=False)
    assert "glare" not in json.loads((out / "viewer.json").read_text())
    with viewer_serve.serving(out) as url:
        page = viewer_browser.open_page(browser, url)
        assert page.locator("#glare").count() == 0 and page.locator("#glare-src").count() == 0
        assert page.evaluate("window.radpano.glare") is None
        page.keyboard.press("g")
        page.click("#fc")
        page.wait_for_timeout(100)
        assert "glareSources" not in page.evaluate("window.radpano.state")
        fetched = page.evaluate("performance.getEntriesByType('resource').map((e) => e.name)")
        assert any(u.endswith("/viewer.js") for u in fetched), fetched
        assert not any("glare" in u for u in fetched), fetched
        box = page.locator("#view").bounding_box()
        page.mouse.move(box["x"] + 300, box["y"] + 250)
        page.wait_for_timeout(50)
        assert float(page.locator("#readout").get_attribute("data-cd")) > 0
        assert page.errors == [], page.errors
        page.close()


# ---------------------------------------------------------------- the sources
def test_sources_are_outlined_on_request_in_false_colour(site, browser):
    size = (960, 540)
    page = viewer_browser.open_page(browser, site["url"], size=size)
    yaw, pitch = 180, 30                 # toward the panel: azimuth 180°, elevation 46°
    look(page, yaw, pitch)
    frames(page)
    assert page.evaluate("window.radpano.glare.marks()") == []
    assert not page.evaluate("window.radpano.state.glareSources")
    page.keyboard.press("g")             # on, but not in false colour: none yet
    page.wait_for_function("window.radpano.state.glareSources === true")
    frames(page)
    assert page.locator("#glare-src").get_attribute("class") == "on"
    assert page.evaluate("window.radpano.glare.marks()") == []
    page.click("#fc")
    box = page.locator("#view").bounding_box()
    page.mouse.move(box["x"] + 250, box["y"] + 330)   # the probe's readout too, for the picture
    got = marked(page, 2)
    before = canvas_rgb(page)            # false colour, outlined
    keep(page, "viewer-glare.png")
    page.click("#glare-src")             # off
    marked(page, 0)
    after = canvas_rgb(page)
    # the pixels the outlines change (but the bar's: the button's colour)
    diff = np.abs(before - after).max(axis=2) > 40
    diff[:45] = False
    ys, xs = np.nonzero(diff)
    f = (size[1] / 2) / math.tan(math.radians(37.5))
    px_per_deg = f * math.pi / 180
    covered = np.zeros(len(xs), bool)
    for g, src in zip(got, SOURCES):
        assert g["lum_cd_m2"] == src["lum_cd_m2"]
        want = page_direction(src["direction"], 0.0)
        assert angle_deg(g["direction"], want) < 1.0, (g, want)
        rho = math.degrees(math.acos(1 - src["omega_sr"] / (2 * math.pi)))
        assert g["radius_deg"] == pytest.approx(rho, rel=1e-9)
        assert g["drawn_deg"] == pytest.approx(rho, abs=0.01)
        # on screen: a ring round the source's projection, its radius the projection's of
        # a circle rho round it (to half a degree more: the white ring's black edge)
        cx, cy = screen_xy(want, yaw, pitch, size)
        r = np.hypot(xs - cx, ys - cy)
        near = r < (rho + 3) * px_per_deg
        assert near.sum() > 6 * rho * px_per_deg, (near.sum(), rho)
        assert abs(xs[near].mean() - cx) < px_per_deg and abs(ys[near].mean() - cy) < px_per_deg, (
            xs[near].mean(), ys[near].mean(), cx, cy)
        lo, hi = (ring_radius_px(want, a, yaw, pitch, size) for a in (rho, rho + 0.5))
        assert 0.9 * lo < np.median(r[near]) < 1.1 * hi, (np.median(r[near]), lo, hi)
        covered |= near
    assert covered.all(), "the outlines changed pixels away from both sources"
    # on again, then looking ahead (+X): the nearest grid direction lists no source
    page.keyboard.press("G")
    marked(page, 2)
    look(page, 0, 0)
    marked(page, 0)
    look(page, 95, 0)                    # nearest: azimuth 90°, which lists them
    marked(page, 2)
    page.click("#fc")                    # false colour off: gone
    marked(page, 0)
    assert page.errors == [], page.errors
    page.close()


# ---------------------------------------------------------------- a broken table
@pytest.mark.parametrize("kind", ["not json", "no dgp", "no right eye", "bad source", "missing"])
def test_a_malformed_glare_json_is_an_error_and_the_viewer_works(office, browser, tmp_path, kind):
    doc = glare_doc()
    if kind == "no dgp":
        del doc["eyes"]["left"][5]["dgp"]
    elif kind == "no right eye":
        del doc["eyes"]["right"]
    elif kind == "bad source":
        doc["eyes"]["left"][12]["sources"][0]["direction"] = [1, 0]
    text = {"not json": '{"eyes": {"left": [', "missing": None}.get(kind, doc)
    out = folder(office, tmp_path / "viewer", text)
    with viewer_serve.serving(out) as url:
        page = viewer_browser.open_page(browser, url)
        status = page.locator("#status").text_content()
        assert status.startswith("error: glare.json: "), status
        words = {"not json": "JSON", "no dgp": "left eye's entry 5: dgp", "no right eye": "right eye",
                 "bad source": "left eye's entry 12: source 0", "missing": "404"}[kind]
        assert words in status, status
        shown = page.locator("#glare")
        assert shown.is_visible() and shown.text_content() == f"glare: error: {status[7:]}"
        assert page.evaluate("window.radpano.glare.readout") is None
        # the rest works: a stage, false colour, the probe, the view turned
        page.click("#stages button[data-stage='E']")
        page.wait_for_function("window.radpano.state.stage === 'E'")
        page.click("#fc")
        page.keyboard.press("g")
        page.evaluate("Object.assign(window.radpano.state, {yaw: 180, pitch: 30})")
        page.wait_for_timeout(150)
        assert page.evaluate("window.radpano.glare.marks()") == []
        box = page.locator("#view").bounding_box()
        page.mouse.move(box["x"] + 320, box["y"] + 200)
        page.wait_for_timeout(50)
        assert float(page.locator("#readout").get_attribute("data-cd")) > 0
        assert canvas_rgb(page).std() > 5
        assert page.locator("#glare").text_content().startswith("glare: error: ")
        errors = [e for e in page.errors if not (kind == "missing" and "404" in e)]
        assert errors == [], page.errors
        page.close()


# ---------------------------------------------------------------- in the headset
# the emulated Quest 3 the lighting mode's headset tests install
from test_viewer_lighting import EMULATE  # noqa: E402


def test_headset_reads_the_left_eyes_table_for_the_head(site, browser):
    """In an emulated Quest 3: the readout under the reticle's label is the left eye's
    table at the head's gaze (ahead at the start, then the head turned 90° to the left);
    the thumbstick's press toggles the outlines."""
    if not IWER.is_file():
        pytest.fail(f"{IWER} is missing: run `npm ci` in viewer/ (make test does)")
    page = viewer_browser.open_page(browser, site["url"] + "?layers=0",
                                    EMULATE % IWER.read_text(), size=(800, 400))
    page.evaluate("window.radpano.enterVR()")
    page.wait_for_function("window.radpano.glare.xrText !== null", timeout=20000)
    r = page.evaluate("window.radpano.glare.readout")
    assert abs((r["azimuth_deg"] + 180) % 360 - 180) < 1 and abs(r["elevation_deg"]) < 1, r
    check(r, "left", r["azimuth_deg"])
    assert page.evaluate("window.radpano.glare.xrText") == f"{r['text']}  ·  gaze, left eye"
    s = math.sqrt(0.5)
    page.evaluate(f"window.__xrdevice.quaternion.set(0, {s}, 0, {s})")     # 90° to the left
    page.wait_for_function("Math.abs(window.radpano.glare.readout.azimuth_deg - 90) < 0.5",
                           timeout=10000)
    r = page.evaluate("window.radpano.glare.readout")
    check(r, "left", r["azimuth_deg"])
    assert r["dgp"] == pytest.approx(0.3, abs=2e-3)
    right = "window.__xrdevice.controllers.right"
    page.evaluate(f"{right}.updateButtonValue('thumbstick', 1)")
    page.wait_for_function("window.radpano.state.glareSources === true", timeout=10000)
    page.evaluate(f"{right}.updateButtonValue('thumbstick', 0)")
    page.wait_for_timeout(200)
    assert page.evaluate("window.radpano.state.glareSources") is True
    page.evaluate(f"{right}.updateButtonValue('thumbstick', 1)")
    page.wait_for_function("window.radpano.state.glareSources === false", timeout=10000)
    page.evaluate(f"{right}.updateButtonValue('thumbstick', 0)")
    assert page.errors == [], page.errors
    page.close()
