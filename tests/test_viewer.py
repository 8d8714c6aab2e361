"""The headset viewer (issue 17) in a real browser: headless Chromium (SwiftShader WebGL)
driven by Playwright, on a tiny synthetic panorama with fiducials.

The panorama (256 × 256, over-under): a grey background whose luminance rises with
azimuth; straight ahead (the image centre, the panorama's forward direction) a red square
of FID_TOP cd/m² in the top half (left eye) and a blue one of FID_BOTTOM cd/m² in the
bottom half (right eye), each with a white bar above it (which way is up). Stage s is
that picture × STAGE_SCALE[s], so each stage reads differently; stage E carries
EXPOSURE=0.5 in its header. Set RADPANO_VIEWER_SHOTS=dir to
keep the screenshots (docs/viewer-*.png are the office scene's, taken the same way
from a small run)."""
from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, read_hdr, write_hdr
from pictures import canvas_rgb
from radpano import hdrio, viewer, viewer_browser, viewer_serve

W, H = 256, 256
FID_TOP, FID_BOTTOM = 150.0, 60.0          # cd/m²
STAGE_SCALE = {"A": 0.6, "B": 0.7, "C": 0.8, "D": 0.9, "E": 1.0}
E_EXPOSURE = 0.5
NODE_MODULES = ROOT / "viewer" / "node_modules"
IWER = NODE_MODULES / "iwer" / "build" / "iwer.js"


def chromium() -> str:
    path = viewer_browser.find_chromium()
    if path is None:
        pytest.skip("chromium is missing: run bin/ensure-chromium (make test does)")
    return path


def panorama_cd() -> np.ndarray:
    """H×W×3 cd/m² per channel: background, the two fiducials."""
    col = np.arange(W)
    bg = 5.0 * 10 ** (2.0 * col / (W - 1))               # 5 … 500 cd/m² round the seam
    pic = np.repeat(np.repeat(bg[None, :, None], H, 0), 3, 2).copy()
    c0, half = W // 2 - 10, H // 2
    for top, lum, rgb in ((True, FID_TOP, (1.0, 0.15, 0.1)), (False, FID_BOTTOM, (0.1, 0.2, 1.0))):
        r0 = (0 if top else half) + half // 2 - 10
        rgb = np.array(rgb) * lum / (np.array(rgb) @ hdrio.LUM_WEIGHTS)
        pic[r0:r0 + 20, c0:c0 + 20] = rgb
        pic[r0 - 7:r0 - 3, c0:c0 + 20] = 1000.0        # a white bar above it: which way is up
    return pic


@pytest.fixture(scope="module")
def site(tmp_path_factory, rad_env):
    """A viewer folder built by radpano.viewer.build from the synthetic stages, served."""
    if not (NODE_MODULES / "three").is_dir():
        pytest.fail("viewer/node_modules is missing: run `npm ci` in viewer/ (make test does)")
    from PIL import Image

    src = tmp_path_factory.mktemp("stages")
    cd = panorama_cd()
    stages = {}
    for s, k in STAGE_SCALE.items():
        exp = E_EXPOSURE if s == "E" else 1.0
        write_hdr(src / f"{s}.hdr", cd * k / hdrio.EFFICACY * exp, rad_env,
                  [f"EXPOSURE={exp:g}"] if s == "E" else None)
        stages[s] = src / f"{s}.hdr"
    shown = np.clip(cd / 200.0, 0, 1) ** (1 / 2.2)          # a plain device mapping for T
    Image.fromarray((shown * 255 + 0.5).astype(np.uint8)).save(src / "T.png")
    out = tmp_path_factory.mktemp("site") / "viewer"
    manifest = viewer.build(out, stages, src / "T.png", "E", 2.2, "test panorama", rad_env)
    with viewer_serve.serving(out) as url:
        yield {"url": url, "dir": out, "manifest": manifest, "stages": stages, "env": rad_env}


@pytest.fixture(scope="module")
def browser():
    pytest.importorskip("playwright.sync_api")
    with viewer_browser.launch_browser(chromium()) as b:
        yield b


def open_page(browser, url: str, init_script: str | None = None, size=(640, 400)):
    """radpano.viewer_browser.open_page (shared with bin/viewer-shot): page.errors holds console
    errors, page errors and any request outside the served folder."""
    return viewer_browser.open_page(browser, url, init_script, size)


def keep(page, name: str) -> None:
    shots = os.environ.get("RADPANO_VIEWER_SHOTS")
    if shots:
        Path(shots).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(shots) / name))


def centre_patch(img: np.ndarray, x: float = 0.5, r: int = 4) -> np.ndarray:
    h, w, _ = img.shape
    cx, cy = int(w * x), h // 2
    return img[cy - r:cy + r, cx - r:cx + r].reshape(-1, 3).mean(axis=0)


def rgbe_precision(eye: int) -> float:
    """The relative luminance error RGBE's 8-bit shared-exponent mantissa allows for a
    fiducial's colour: at most half a step of max/128 in each channel."""
    rgb = np.array((1.0, 0.15, 0.1) if eye == 0 else (0.1, 0.2, 1.0))
    return float(rgb.max() / 256 / (rgb @ hdrio.LUM_WEIGHTS))


def red(r: float, g: float, b: float) -> bool:
    """The top half's fiducial as the device mapping shows it (its red channel clips)."""
    return r > 200 and r - max(g, b) > 60


def blue(r: float, g: float, b: float) -> bool:
    return b > 150 and b - max(r, g) > 60


def upright(img: np.ndarray, colour) -> bool:
    """Down the centre column: the fiducial (colour(r, g, b)) with the white bar above
    it and none below."""
    col = img[:, img.shape[1] // 2]
    rows = [y for y, (r, g, b) in enumerate(col) if colour(r, g, b)]
    white = [y for y, px in enumerate(col) if min(px) > 235]
    return bool(rows) and any(rows[0] - 40 < y < rows[0] for y in white) and \
        not any(rows[-1] < y < rows[-1] + 40 for y in white)


def not_mirrored(img: np.ndarray) -> bool:
    """The background's luminance rises with the column, i.e. to the viewer's right."""
    q = img.shape[1] // 5
    return img[:, :q].mean() + 20 < img[:, -q:].mean()


def expected_lum(site, stage: str, row: int, col: int) -> float:
    """The linear picture's luminance at a pixel, as Radiance's pvalue decodes it."""
    pic = site["stages"][stage]
    info = hdrio.header_info(pic, site["env"])
    return float(hdrio.luminance(read_hdr(pic, site["env"])[row, col], info["exposure"]))


def read_at_centre(page) -> tuple[float, dict]:
    box = page.locator("#view").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.wait_for_timeout(50)
    shown = float(page.locator("#readout").get_attribute("data-cd"))
    p = page.evaluate(f"window.radpano.readAt({box['x'] + box['width'] / 2}, "
                      f"{box['y'] + box['height'] / 2})")
    return shown, p


def test_desktop_view_renders_without_errors(site, browser):
    page = open_page(browser, site["url"])
    img = canvas_rgb(page)
    keep(page, "viewer-desktop.png")
    assert page.errors == [], page.errors
    assert img.std() > 10, "the canvas is blank"
    # straight ahead at start, left eye: the top half's red fiducial, through stage T
    r, g, b = centre_patch(img)
    assert red(r, g, b), (r, g, b)
    assert upright(img, red) and not_mirrored(img)
    page.close()


def test_reticle_reads_the_linear_luminance(site, browser):
    page = open_page(browser, site["url"])
    for eye, stage, fid in ((0, "T", FID_TOP), (1, "E", FID_BOTTOM), (1, "B", FID_BOTTOM)):
        page.select_option("#eye", str(eye))
        page.evaluate(f"window.radpano.showStage('{stage}')")
        page.wait_for_function(f"window.radpano.state.stage === '{stage}'")
        shown, p = read_at_centre(page)
        linear = "E" if stage == "T" else stage
        want = expected_lum(site, linear, p["row"], p["col"])
        assert p["row"] >= (H // 2 if eye else 0) and p["row"] < (H if eye else H // 2)
        # the same RGBE pixel, decoded as Radiance does: equal to float32 precision, and
        # the fiducial's luminance within the encoding's (8-bit mantissa) precision
        assert shown == pytest.approx(want, rel=1e-5), (stage, shown, want)
        assert shown == pytest.approx(fid * STAGE_SCALE[linear], rel=rgbe_precision(eye)), stage
    # a pixel off the fiducial, on the background gradient: drag the view round
    box = page.locator("#view").bounding_box()
    page.mouse.move(box["x"] + 100, box["y"] + 200)
    page.mouse.down()
    page.mouse.move(box["x"] + 300, box["y"] + 250, steps=4)
    page.mouse.up()
    page.mouse.move(box["x"] + 200, box["y"] + 120)
    page.wait_for_timeout(50)
    shown = float(page.locator("#readout").get_attribute("data-cd"))
    p = page.evaluate(f"window.radpano.readAt({box['x'] + 200}, {box['y'] + 120})")
    assert shown == pytest.approx(expected_lum(site, "B", p["row"], p["col"]), rel=1e-5)
    assert page.errors == [], page.errors
    page.close()


def test_false_colour_changes_the_picture(site, browser):
    page = open_page(browser, site["url"])
    before = canvas_rgb(page)
    page.click("#fc")
    page.wait_for_timeout(200)
    after = canvas_rgb(page)
    keep(page, "viewer-false-colour.png")
    assert np.abs(after - before).mean() > 20
    assert page.locator("#legend").is_visible()
    # 150 cd/m² on a 1…1000 cd/m² log scale: t ≈ 0.72, yellow-orange (red high, blue low)
    lo, hi = site["manifest"]["false_colour"]["min_cd_m2"], site["manifest"]["false_colour"]["max_cd_m2"]
    assert (lo, hi) == (1.0, 1000.0)
    r, g, b = centre_patch(after)
    assert r > 200 and b < 60, (r, g, b)
    assert page.errors == [], page.errors
    page.close()


def test_stage_switcher_loads_each_stage(site, browser):
    page = open_page(browser, site["url"])
    names = [s["name"] for s in site["manifest"]["stages"]]
    assert names == ["T", "A", "B", "C", "D", "E"]
    assert page.evaluate("window.radpano.state.stage") == "T"       # the default
    means = {}
    for name in names:
        page.click(f"#stages button[data-stage='{name}']")
        page.wait_for_function(f"window.radpano.state.stage === '{name}'")
        page.wait_for_timeout(100)
        shown, p = read_at_centre(page)
        linear = "E" if name == "T" else name
        assert shown == pytest.approx(FID_TOP * STAGE_SCALE[linear], rel=rgbe_precision(0)), name
        means[name] = canvas_rgb(page).mean()
    # each linear stage shows brighter than the one before at the same exposure
    lin = [means[s] for s in "ABCDE"]
    assert all(a < b for a, b in zip(lin, lin[1:])), means
    assert page.errors == [], page.errors
    page.close()


def test_sky_sweep_entries_switch_and_read_their_own_sky(site, browser, tmp_path):
    """A sky sweep's other skies are entries of the switcher: "<sky> T" shows that sky's
    stage T and its probe reads that sky's linear picture; "<sky> E" shows the linear
    picture at the run's own device exposure (one mapping for every sky)."""
    from PIL import Image

    cd = panorama_cd() * 0.25                       # the overcast sky: a quarter the light
    write_hdr(tmp_path / "E_over.hdr", cd / hdrio.EFFICACY, site["env"])
    Image.fromarray((np.clip(cd / 200.0, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)
                    ).save(tmp_path / "T_over.png")
    out = tmp_path / "viewer"
    shutil.copyfile(site["dir"] / "T.png", tmp_path / "T.png")     # the site's keeps 2 links
    manifest = viewer.build(out, site["stages"], tmp_path / "T.png", "E", 2.2, "skies",
                            site["env"], skies=[{"name": "overcast",
                                                 "device_png": tmp_path / "T_over.png",
                                                 "linear": tmp_path / "E_over.hdr"}],
                            sky="clear")
    assert manifest["skies"] == ["clear", "overcast"]
    assert [s["name"] for s in manifest["stages"]][-2:] == ["overcast T", "overcast E"]
    with viewer_serve.serving(out) as url:
        page = open_page(browser, url)
        shown = {}
        for name in ("T", "overcast T", "overcast E"):
            page.click(f"#stages button[data-stage='{name}']")
            page.wait_for_function(f"window.radpano.state.stage === {name!r}")
            page.wait_for_timeout(100)
            shown[name] = (read_at_centre(page)[0], canvas_rgb(page).mean())
            sky, stage = name.split() if " " in name else ("clear", name)
            assert page.locator("#status").text_content() == \
                f"skies · sky {sky} · stage {stage}", name
        assert shown["T"][0] == pytest.approx(FID_TOP * STAGE_SCALE["E"],
                                              rel=rgbe_precision(0))
        for name in ("overcast T", "overcast E"):      # the probe reads the overcast sky
            assert shown[name][0] == pytest.approx(FID_TOP * 0.25, rel=rgbe_precision(0)), name
        assert shown["overcast T"][1] < shown["T"][1] - 10, shown   # its own, darker, T
        assert page.errors == [], page.errors
        page.close()


def local_range(img: np.ndarray) -> np.ndarray:
    """Each pixel's largest step to a pixel of its 3 x 3 neighbourhood, over the channels."""
    p = np.pad(img, ((1, 1), (1, 1), (0, 0)), mode="edge")
    h, w, _ = img.shape
    near = np.stack([p[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] for dy in (-1, 0, 1) for dx in (-1, 0, 1)])
    return (near.max(axis=0) - near.min(axis=0)).max(axis=2)


def test_the_folder_links_the_pictures_rather_than_copying_them(site):
    """A headset-size stage is hundreds of MB: the folder holds a second name for it."""
    for name, pic in site["stages"].items():
        assert os.path.samefile(site["dir"] / f"{name}.hdr", pic), name
    assert (site["dir"] / "T.png").stat().st_nlink == 2


def test_tiles_show_the_same_picture_as_one_texture(site, browser):
    """A picture larger than the GPU's texture limit is cut into tiles (forced here: 40
    texels a side, 7 x 4 tiles an eye): the same pixels on screen as one texture — ahead,
    across the 360° seam, near the zenith and the nadir, both eyes, stage T, a linear
    stage, false colour — and the same luminance readings (the probe reads the picture)."""
    one = open_page(browser, site["url"] + "?stage=T")
    tiled = open_page(browser, site["url"] + "?stage=T&maxtex=40")
    assert tiled.evaluate("window.radpano.tiles") == {"limit": 40, "nx": 7, "ny": 4}
    assert one.evaluate("window.radpano.tiles")["nx"] == 1
    for page in (one, tiled):
        page.select_option("#eye", "sbs")
    for stage, fc in (("T", False), ("E", False), ("E", True)):
        for page in (one, tiled):
            page.evaluate(f"window.radpano.showStage('{stage}')")
            page.wait_for_function(f"window.radpano.state.stage === '{stage}'")
            if page.evaluate("window.radpano.state.fc") != fc:
                page.click("#fc")
        for yaw, pitch in ((0, 0), (180, 0), (93, 10), (30, 80), (-100, -75)):
            shots = []
            for page in (one, tiled):
                page.evaluate(f"Object.assign(window.radpano.state, {{yaw: {yaw}, pitch: {pitch}}})")
                page.wait_for_timeout(120)
                shots.append(canvas_rgb(page))
            # the same but for bilinear filtering's rounding: a level or two, and at a sharp
            # edge a few per cent of the step across it (the filter's subtexel weights round
            # by where the texel sits in its texture); a tile edge read wrong (a border not
            # wrapped, a texel off) is half the step or more
            diff = np.abs(shots[0] - shots[1]).max(axis=2)
            # (false colour's log scale steepens the rounding at an edge's dark foot)
            allowed = 2 + (0.25 if fc else 0.06) * local_range(shots[0])
            assert shots[0].std() > 5, (stage, yaw, pitch)
            # near a pole the picture is minified (no mipmaps): a rounding there picks the
            # neighbour column at a few scattered pixels
            bad = int((diff > allowed).sum())
            assert bad <= (40 if abs(pitch) >= 75 else 0) and diff.mean() < 0.05, (
                stage, fc, yaw, pitch, bad, diff.mean())
    # and where the projection puts it: the left eye's red fiducial (columns 118..137 of
    # 256) straight ahead spans azimuth 2π(128 - c)/256 from its edge c = 118 to c = 138, on the
    # left half of the canvas (320 x 400, vertical field 75°)
    for page in (one, tiled):
        page.evaluate("window.radpano.showStage('T')")
        page.wait_for_function("window.radpano.state.stage === 'T'")
        if page.evaluate("window.radpano.state.fc"):
            page.click("#fc")
        page.evaluate("Object.assign(window.radpano.state, {yaw: 0, pitch: 0})")
        page.wait_for_timeout(120)
        row = canvas_rgb(page)[200, :320]
        cols = [x for x, px in enumerate(row) if red(*px)]
        f = 160 / (np.tan(np.radians(37.5)) * 0.8)
        edge = [160 - f * np.tan(2 * np.pi * (128 - c) / 256) for c in (118, 138)]
        assert cols[0] == pytest.approx(edge[0], abs=1.5) and cols[-1] + 1 == pytest.approx(
            edge[1], abs=1.5), (cols[0], cols[-1], edge)
    for x, y in ((50, 60), (320, 200), (600, 390)):
        a, b = (p.evaluate(f"window.radpano.readAt({x}, {y})") for p in (one, tiled))
        assert a == b
    assert one.errors == [] and tiled.errors == [], (one.errors, tiled.errors)
    one.close()
    tiled.close()


# iwer in the page before it loads: an emulated Quest 3, both eyes side by side on the
# canvas. With layers, iwer's WebXR Layers polyfill: iwer 2.5 skips it where the browser
# has XRMediaBinding (Chromium does) and then overwrites its XRWebGLBinding with its own
# (no layers), so XRMediaBinding is hidden first and the polyfill's binding kept.
EMULATE = """
(() => {
  %s
  const layers = %s;
  if (layers) {
    delete globalThis.XRMediaBinding;
    let kept;
    Object.defineProperty(globalThis, 'XRWebGLBinding', { configurable: true,
      get: () => kept,
      set: (v) => { if (!(kept && 'createEquirectLayer' in kept.prototype)) kept = v; } });
  }
  const device = new IWER.XRDevice(IWER.metaQuest3, { stereoEnabled: true });
  device.installRuntime({ forceInstall: true, polyfillLayers: layers });
  window.__xrdevice = device;
})();
"""


@pytest.mark.parametrize("layers", ["0", "1"])
def test_emulated_headset_eyes_and_forward(site, browser, layers):
    if not IWER.is_file():
        pytest.fail(f"{IWER} is missing: run `npm ci` in viewer/ (make test does)")
    page = open_page(browser, site["url"] + f"?layers={layers}",
                     EMULATE % (IWER.read_text(), "true" if layers == "1" else "false"), size=(800, 400))
    page.evaluate("window.radpano.enterVR()")
    page.wait_for_function("window.radpano.xrReadout !== undefined", timeout=20000)
    page.wait_for_timeout(500)
    img = canvas_rgb(page)
    keep(page, f"viewer-xr-eyes{'-layer' if layers == '1' else ''}.png")
    # the path asked for: the equirect layer (stage T) where layers exist, else spheres
    assert page.evaluate("Boolean(window.radpano.xr.layer)") == (layers == "1")
    h, w, _ = img.shape
    left, right = img[:, : w // 2], img[:, w // 2:]
    if layers == "0":
        from PIL import Image
        shots = os.environ.get("RADPANO_VIEWER_SHOTS")
        if shots:
            Image.fromarray(left.astype(np.uint8)).save(Path(shots) / "viewer-xr-left.png")
            Image.fromarray(right.astype(np.uint8)).save(Path(shots) / "viewer-xr-right.png")
    # each eye looks straight ahead at session start: its own half's fiducial in front
    lr, lg, lb = centre_patch(left)
    rr, rg, rb = centre_patch(right)
    assert red(lr, lg, lb), ("left eye", lr, lg, lb)
    assert blue(rr, rg, rb), ("right eye", rr, rg, rb)
    assert upright(left, red) and upright(right, blue)
    assert not_mirrored(left) and not_mirrored(right)
    # the reticle (on the emulated controller's ray, which points ahead) reads the forward
    # pixel's luminance from the left eye's half
    xr = page.evaluate("window.radpano.xrReadout")
    assert abs(xr["az"]) < 1 and abs(xr["alt"]) < 1, xr
    assert xr["L"] == pytest.approx(FID_TOP, rel=rgbe_precision(0))
    assert page.errors == [], page.errors
    page.close()


@pytest.mark.workflow
def test_workflow_viewer_opens_and_renders(tiny_all, browser):
    """The viewer folder the tiny office's `all` makes renders in Chromium."""
    wd = tiny_all
    folder = wd / "results" / "office" / "viewer"
    assert sorted(p.name for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")) == \
        ["A.hdr", "B.hdr", "C.hdr", "D.hdr", "E.hdr", "T.png", "glare.json", "index.html",
         "viewer.js", "viewer.json"]
    # the glare study's table, as the workflow made it (rules/glare.smk)
    assert (folder / "glare.json").read_bytes() == (wd / "results/office/glare.json").read_bytes()
    assert json.loads((folder / "viewer.json").read_text())["glare"] == "glare.json"
    # copies, byte for byte, of what the workflow made
    for s in "ABCDE":
        assert (folder / f"{s}.hdr").read_bytes() == (wd / "results/office" / f"{s}.hdr").read_bytes()
    assert (folder / "T.png").read_bytes() == (wd / "results/office/E_quest2.png").read_bytes()
    with viewer_serve.serving(folder) as url:
        page = open_page(browser, url)
        img = canvas_rgb(page)
        assert page.errors == [], page.errors
        assert img.std() > 5, "the canvas is blank"
        page.close()


# ---------------------------------------------------------------- the server
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_binds_localhost_by_default(site):
    port = _free_port()
    p = subprocess.Popen([sys.executable, str(ROOT / "bin" / "serve"), str(site["dir"]),
                          "--port", str(port)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True)
    try:
        head = p.stdout.readline() + p.stdout.readline()
        assert f"http://localhost:{port}/" in head
        assert f"adb reverse tcp:{port} tcp:{port}" in head, head
        deadline = time.time() + 10
        while True:
            try:
                body = urllib.request.urlopen(f"http://127.0.0.1:{port}/viewer.json", timeout=2).read()
                break
            except OSError:
                assert time.time() < deadline, "the server did not answer"
                time.sleep(0.1)
        assert b'"stages"' in body
        out = subprocess.run(["ss", "-Hltn", f"sport = :{port}"], capture_output=True,
                             text=True).stdout if shutil.which("ss") else ""
        if out:
            local = out.split()[3]                 # State Recv-Q Send-Q Local Peer
            assert local == f"127.0.0.1:{port}", out
    finally:
        p.terminate()
        p.wait(10)


def test_serve_help():
    out = subprocess.run([sys.executable, str(ROOT / "bin" / "serve"), "--help"],
                         capture_output=True, text=True)
    assert out.returncode == 0 and "--lan" in out.stdout and "127.0.0.1" in out.stdout


def test_make_server_binds_loopback_unless_lan(site):
    server, url = viewer_serve.make_server(site["dir"], 0)
    try:
        assert server.server_address[0] == "127.0.0.1" and url.startswith("http://localhost:")
    finally:
        server.server_close()


def test_lan_certificate_names_the_address(tmp_path):
    if not shutil.which("openssl"):
        pytest.skip("openssl is missing")
    cert, key = viewer_serve.self_signed(tmp_path / "cert", "192.0.2.7")
    text = subprocess.run(["openssl", "x509", "-in", str(cert), "-noout", "-text"],
                          capture_output=True, text=True, check=True).stdout
    assert "IP Address:192.0.2.7" in text
    assert key.stat().st_mode & 0o077 == 0
    # made once, then kept
    assert viewer_serve.self_signed(tmp_path / "cert", "192.0.2.7") == (cert, key)


def test_npm_missing_is_one_clear_line(tmp_path, monkeypatch):
    for f in ("package.json", "package-lock.json"):
        shutil.copyfile(ROOT / "viewer" / f, tmp_path / f)
    monkeypatch.setenv("PATH", str(tmp_path / "nowhere"))
    with pytest.raises(viewer.NpmMissing) as exc:
        viewer.ensure_node_modules(tmp_path)
    msg = str(exc.value)
    assert "\n" not in msg and "npm" in msg and "install" in msg
