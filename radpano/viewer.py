"""The headset viewer (issue 17): a static WebXR page in results/<scene>/viewer/.

`build` assembles the folder from the workflow's outputs, which it only reads: the page
(viewer/index.html, viewer/viewer.js), the three.js files it imports (from
viewer/node_modules, installed by `npm ci`), the device-mapped PNG and the linear stage
pictures (hard links where the file system allows, else copies), and `viewer.json`, the
manifest the page reads (the stages, each picture's EXPOSURE, the exposure that makes
the linear view look like the device mapping, the false-colour range). `serve` is
bin/serve's server: 127.0.0.1 unless told otherwise, HTTPS with a self-signed
certificate on the LAN.
"""
from __future__ import annotations

import functools
import http.server
import json
import math
import os
import shutil
import socket
import ssl
import subprocess
from pathlib import Path

import numpy as np

from radpano import hdrio

ROOT = Path(__file__).resolve().parent.parent
PAGE_DIR = ROOT / "viewer"
# headless Chromium with WebGL2 in software (SwiftShader), as the tests and the benchmark
# open the page
HEADLESS_ARGS = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                 "--ignore-gpu-blocklist"]


def find_chromium() -> str | None:
    """Debian's chromium (bin/ensure-chromium installs it), or None where there is none."""
    return shutil.which("chromium") or shutil.which("chromium-browser")
# what the page imports, as node_modules path -> path in the served folder (lib/)
LIBRARIES = {
    "three/build/three.module.js": "lib/three.module.js",
    "three/build/three.core.js": "lib/three.core.js",
    "three/LICENSE": "lib/three.LICENSE",
}
PAGE_FILES = ["index.html", "viewer.js"]


class NpmMissing(RuntimeError):
    """npm is not installed: the page's libraries cannot be installed."""


def ensure_node_modules(page_dir: Path = PAGE_DIR) -> Path:
    """`npm ci` in viewer/ unless its stamp is newer than package.json and the lockfile
    (the Makefile's stamp too); one run at a time (a lock on the lockfile). Returns
    viewer/node_modules."""
    import fcntl

    modules = page_dir / "node_modules"
    stamp = modules / ".installed"
    lock = page_dir / "package-lock.json"

    def fresh() -> bool:
        return stamp.is_file() and all(stamp.stat().st_mtime >= (page_dir / f).stat().st_mtime
                                       for f in ("package.json", "package-lock.json"))

    if fresh():
        return modules
    if shutil.which("npm") is None:
        raise NpmMissing("npm is missing: install Node.js and npm (Debian: sudo apt-get "
                         "install nodejs npm); the viewer's libraries come from the npm registry")
    with open(lock) as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        if not fresh():
            p = subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=page_dir,
                               capture_output=True, text=True)
            if p.returncode != 0:
                raise RuntimeError(f"npm ci in {page_dir} failed: {p.stderr.strip()[-2000:]}")
            stamp.touch()
    return modules


def device_exposure(device_rgb8: np.ndarray, linear_cd: np.ndarray, gamma: float) -> float:
    """The factor k with display ≈ (k · cd/m²)^(1/γ) that best matches the device mapping.

    device_rgb8: H×W×3 bytes of the tone-mapped picture; linear_cd: H×W×3 cd/m² per
    channel of the picture it was mapped from. k is the median over well-exposed pixels of
    the linearised display luminance over the simulated luminance, so the linear view at
    exposure 0 EV looks like stage T (the device's mapping is not one factor: this is its
    typical slope)."""
    shown = (np.asarray(device_rgb8, np.float64) / 255.0) ** gamma @ hdrio.LUM_WEIGHTS
    lum = np.asarray(linear_cd, np.float64) @ hdrio.LUM_WEIGHTS
    ok = (shown > 0.02) & (shown < 0.98) & (lum > 0)
    if not ok.any():
        ok = lum > 0
    if not ok.any():
        return 1.0
    return float(np.median(shown[ok] / lum[ok]))


def false_colour_range(lum: np.ndarray) -> tuple[float, float]:
    """Whole decades round the 1st and 99.9th percentiles of the positive luminances."""
    pos = lum[lum > 0]
    if pos.size == 0:
        return 0.1, 1000.0
    lo = 10.0 ** math.floor(math.log10(float(np.percentile(pos, 1))))
    hi = 10.0 ** math.ceil(math.log10(float(np.percentile(pos, 99.9))))
    return lo, max(hi, lo * 10)


def link_or_copy(src: Path, dst: Path) -> None:
    """dst as a hard link to src (no second copy of a headset-size picture on disk), or a
    copy where the two cannot share one file (another file system)."""
    dst.unlink(missing_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


def build(out_dir: Path, stages: dict[str, Path], device_png: Path, source_stage: str,
          gamma: float, title: str, env: dict[str, str],
          node_modules: Path = PAGE_DIR / "node_modules", forward_deg: float = 0.0) -> dict:
    """Write the viewer folder: page, libraries, pictures (copied) and viewer.json.

    stages: stage name -> its linear picture (.hdr), in the switcher's order;
    device_png: stage T's PNG, mapped from stages[source_stage]; forward_deg: the scene
    azimuth (degrees from Radiance's +X) the picture's centre column faces, which the page
    shows in front at session start. Returns the manifest."""
    from PIL import Image

    out_dir = Path(out_dir)
    (out_dir / "lib").mkdir(parents=True, exist_ok=True)
    for name in PAGE_FILES:
        shutil.copyfile(PAGE_DIR / name, out_dir / name)
    for src, dst in LIBRARIES.items():
        if not (node_modules / src).is_file():
            raise FileNotFoundError(f"{node_modules / src} is missing: run `npm ci` in "
                                    f"{node_modules.parent}")
        shutil.copyfile(node_modules / src, out_dir / dst)
    entries = [{"name": "T", "kind": "device", "file": "T.png", "linear": source_stage}]
    link_or_copy(device_png, out_dir / "T.png")
    for name, pic in stages.items():
        link_or_copy(pic, out_dir / f"{name}.hdr")
        entries.append({"name": name, "kind": "linear", "file": f"{name}.hdr",
                        "exposure": float(hdrio.header_info(Path(pic), env)["exposure"])})
    src_cd = hdrio.read_cd(stages[source_stage], env)
    with Image.open(device_png) as im:
        dev = np.asarray(im.convert("RGB"))
    k = device_exposure(dev, src_cd, gamma)
    lo, hi = false_colour_range(src_cd @ hdrio.LUM_WEIGHTS)
    manifest = {
        "title": title,
        "width": int(dev.shape[1]), "height": int(dev.shape[0]),
        "stages": entries, "default": "T",
        "gamma": gamma, "exposure": k,
        "false_colour": {"min_cd_m2": lo, "max_cd_m2": hi},
        "luminance": {"weights": hdrio.LUM_WEIGHTS.tolist(), "efficacy": hdrio.EFFICACY},
        "forward_azimuth_deg": forward_deg,
    }
    (out_dir / "viewer.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


# ---------------------------------------------------------------- serving it
def self_signed(cert_dir: Path, host_ip: str) -> tuple[Path, Path]:
    """A self-signed certificate for the LAN address (openssl), made once and kept."""
    cert_dir.mkdir(parents=True, exist_ok=True)
    cert, key = cert_dir / "cert.pem", cert_dir / "key.pem"
    if not (cert.is_file() and key.is_file()):
        if shutil.which("openssl") is None:
            raise RuntimeError("--lan needs openssl to make a certificate: install the "
                               "Debian package openssl")
        subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes",
                        "-days", "825", "-subj", "/CN=radpano viewer",
                        "-addext", f"subjectAltName=IP:{host_ip},DNS:localhost",
                        "-keyout", str(key), "-out", str(cert)],
                       check=True, capture_output=True)
        os.chmod(key, 0o600)
    return cert, key


def lan_address() -> str:
    """This machine's address on the LAN (the interface of the default route)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))      # TEST-NET: nothing is sent
            return s.getsockname()[0]
        except OSError:
            return "127.0.0.1"


class StaticHandler(http.server.SimpleHTTPRequestHandler):
    """Static files, with the MIME types the page needs and one log line per request."""

    extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map,
                      ".js": "text/javascript", ".hdr": "application/octet-stream",
                      ".json": "application/json"}

    def end_headers(self) -> None:
        self.send_header("Cache-Control", "no-cache")
        super().end_headers()


def make_server(folder: Path, port: int, lan: bool = False,
                cert_dir: Path | None = None) -> tuple[http.server.ThreadingHTTPServer, str]:
    """The server (not yet serving) and its URL: 127.0.0.1, or every interface over HTTPS
    with a self-signed certificate when lan is set."""
    handler = functools.partial(StaticHandler, directory=str(folder))
    host = "0.0.0.0" if lan else "127.0.0.1"
    server = http.server.ThreadingHTTPServer((host, port), handler)
    port = server.server_address[1]
    if not lan:
        return server, f"http://localhost:{port}/"
    ip = lan_address()
    # beside the folder, never inside it (the key must not be served)
    cert, key = self_signed(cert_dir or Path(folder).resolve().parent / "viewer-cert", ip)
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.load_cert_chain(cert, key)
    server.socket = ctx.wrap_socket(server.socket, server_side=True)
    return server, f"https://{ip}:{port}/"
