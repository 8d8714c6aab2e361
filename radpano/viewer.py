"""The headset viewer (issue 17): a static WebXR page in results/<scene>/viewer/.

`build` assembles the folder from the workflow's outputs, which it only reads: the page
(viewer/index.html, viewer/viewer.js), the three.js files it imports (from
viewer/node_modules, installed by `npm ci`), the device-mapped PNG and the linear stage
pictures (hard links where the file system allows, else copies), and `viewer.json`, the
manifest the page reads (the stages, each picture's EXPOSURE, the exposure that makes
the linear view look like the device mapping, the false-colour range).

With `lighting` (issue 31) the folder also holds each luminaire group's linear picture
(groups/<name>.hdr) and each lighting preset's stage-T PNG (presets/<name>.png), and the
manifest's "lighting" says how the page composes them on the GPU: composed = Σ_g dim_g ·
(rgb_g / nominal_rgb_g) ⊙ picture_g / EXPOSURE_g (`compose`, the page's own sum).
Serving the folder is radpano/viewer_serve.py's (bin/serve); driving it in headless
Chromium radpano/viewer_browser.py's (the tests, bin/viewer-shot).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from radpano import hdrio

ROOT = Path(__file__).resolve().parent.parent
PAGE_DIR = ROOT / "viewer"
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
          node_modules: Path = PAGE_DIR / "node_modules", forward_deg: float = 0.0,
          lighting: dict[str, Any] | None = None,
          skies: list[dict[str, Any]] | None = None, sky: str | None = None,
          glare: Path | None = None) -> dict:
    """Write the viewer folder: page, libraries, pictures (copied) and viewer.json.

    stages: stage name -> its linear picture (.hdr), in the switcher's order;
    device_png: stage T's PNG, mapped from stages[source_stage]; forward_deg: the scene
    azimuth (degrees from Radiance's +X) the picture's centre column faces, which the page
    shows in front at session start. lighting (optional, issue 31): the luminaire groups
    and presets the page composes, as `lighting_manifest` takes them; without it the
    manifest has no "lighting" key (and is what it was before lighting existed).
    skies (optional, a sky sweep): the other skies' {name, device_png, linear}, each shown
    as two more entries of the switcher, "<sky> T" (its stage T) and "<sky> <stage>" (its
    linear picture, at this run's device exposure, so the skies compare on one mapping);
    sky: this run's sky's name (the manifest's "skies" lists it first). glare
    (optional, issue 33): glare.json (radpano.glare.viewer_json), copied as glare.json
    and named by the manifest's "glare": the page reads the DGP and Ev of the gaze
    direction it shows. Returns the manifest."""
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
    for sk in skies or []:
        n = sk["name"]
        (out_dir / "skies" / n).mkdir(parents=True, exist_ok=True)
        link_or_copy(Path(sk["device_png"]), out_dir / "skies" / n / "T.png")
        link_or_copy(Path(sk["linear"]), out_dir / "skies" / n / f"{source_stage}.hdr")
        entries.append({"name": f"{n} T", "kind": "device", "file": f"skies/{n}/T.png",
                        "linear": f"{n} {source_stage}", "sky": n})
        entries.append({"name": f"{n} {source_stage}", "kind": "linear",
                        "file": f"skies/{n}/{source_stage}.hdr", "sky": n,
                        "exposure": float(hdrio.header_info(Path(sk["linear"]),
                                                            env)["exposure"])})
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
    if skies:
        manifest["skies"] = [sky or "sky", *(sk["name"] for sk in skies)]
    if glare is not None:
        shutil.copyfile(glare, out_dir / "glare.json")
        manifest["glare"] = "glare.json"
    if lighting is not None:
        manifest["lighting"] = lighting_manifest(out_dir, lighting, gamma, env,
                                                 (manifest["width"], manifest["height"]),
                                                 source_stage)
    (out_dir / "viewer.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


# ---------------------------------------------------------------- light groups (issue 31)
CCT_RANGE = (2700, 6500, 10)        # K: the page's CCT sliders, and the table's default steps


def cct_table(min_k: int = CCT_RANGE[0], max_k: int = CCT_RANGE[1],
              step_k: int = CCT_RANGE[2]) -> dict[str, Any]:
    """The manifest's cct_table: radpano.cct's unit-luminance Radiance RGB of the Planckian
    locus at min_k, min_k + step_k, ... max_k (the page interpolates between entries)."""
    from radpano import cct

    if step_k <= 0 or max_k <= min_k or (max_k - min_k) % step_k:
        raise ValueError(f"cct_table: {min_k}..{max_k} K is no whole number of {step_k} K steps")
    return {"min_k": min_k, "max_k": max_k, "step_k": step_k,
            "rgb": [[float(v) for v in row] for row in cct.rgb_table(min_k, max_k, step_k)]}


def cct_rgb(table: dict[str, Any], kelvin: float) -> list[float]:
    """The table's RGB at `kelvin` (clamped to its range), linear between entries: the same
    operations, in the same order, as the page's cctRGB, so both give the same doubles."""
    rgb = table["rgb"]
    x = (kelvin - table["min_k"]) / table["step_k"]
    x = min(max(x, 0.0), len(rgb) - 1.0)
    i = min(math.floor(x), len(rgb) - 2)
    t = x - i
    return [rgb[i][c] + (rgb[i + 1][c] - rgb[i][c]) * t for c in range(3)]


def group_factors(lighting: dict[str, Any], state: dict[str, dict[str, Any]]) -> list[list[float]]:
    """Each group's factor per channel, dim · rgb / nominal_rgb · 179 / EXPOSURE (cd/m² from
    the stored value), in the manifest's group order, for a state {group: {dim, rgb}} (a
    preset's "groups"; a group it leaves out is off). As the page computes them."""
    out = []
    for g in lighting["groups"]:
        s = state.get(g["name"])
        if s is None:
            out.append([0.0, 0.0, 0.0])
            continue
        out.append([s["dim"] * s["rgb"][c] / g["nominal_rgb"][c] * hdrio.EFFICACY / g["exposure"]
                    for c in range(3)])
    return out


def compose(lighting: dict[str, Any], stored: list[np.ndarray],
            state: dict[str, dict[str, Any]]) -> np.ndarray:
    """The composed picture in cd/m² per channel: Σ_g factor_g ⊙ stored_g, where stored_g
    is group g's picture as stored (H×W×3, EXPOSURE not undone) and the factors are
    `group_factors`."""
    f = group_factors(lighting, state)
    out = np.zeros_like(np.asarray(stored[0], np.float64))
    for fg, pic in zip(f, stored):
        out += np.asarray(pic, np.float64) * np.asarray(fg)
    return out


def _safe_name(name: str, what: str) -> str:
    if not isinstance(name, str) or not name or "/" in name or "\\" in name or name.startswith("."):
        raise ValueError(f"lighting: {what} name {name!r} cannot name a file")
    return name


def lighting_manifest(out_dir: Path, lighting: dict[str, Any], gamma: float,
                      env: dict[str, str], size: tuple[int, int],
                      source_stage: str) -> dict[str, Any]:
    """The manifest's "lighting", its files put into out_dir (hard links, else copies).

    lighting: {"stage": the linear stage the groups add up to (default source_stage),
    "groups": [{"name", "picture": Path of its linear .hdr (the stages' size),
    "nominal_rgb": [r, g, b], "nominal_cct_k": K or None, "recolourable": bool}],
    "presets": [{"name", "groups": {group: {"dim", "rgb", "cct_k"}}, "device_png": Path
    of its stage-T PNG, "linear": Path of its composed linear picture}], "reference_preset"
    (default the first), "cct_table" (default `cct_table()`), "log" (default True)}.
    Written: groups/<name>.hdr with its header's EXPOSURE, presets/<name>.png with the
    exposure k that makes the linear view look like that preset's stage T
    (`device_exposure` of its PNG against its linear picture), reference_exposure the
    reference preset's k. size: (W, H) of the stages, which every picture must have."""
    groups_dir, presets_dir = out_dir / "groups", out_dir / "presets"
    groups_dir.mkdir(exist_ok=True)
    presets_dir.mkdir(exist_ok=True)
    groups, names = [], set()
    for g in lighting["groups"]:
        name = _safe_name(g["name"], "group")
        if name in names:
            raise ValueError(f"lighting: group {name} twice")
        names.add(name)
        info = hdrio.header_info(Path(g["picture"]), env)
        if (info["width"], info["height"]) != tuple(size):
            raise ValueError(f"lighting: group {name}'s picture is {info['width']}x"
                             f"{info['height']}, the stages {size[0]}x{size[1]}")
        link_or_copy(Path(g["picture"]), groups_dir / f"{name}.hdr")
        nominal = [float(v) for v in g["nominal_rgb"]]
        if len(nominal) != 3 or min(nominal) <= 0:
            raise ValueError(f"lighting: group {name}'s nominal_rgb {nominal} is not 3 positive values")
        cct_k = g.get("nominal_cct_k")
        groups.append({"name": name, "file": f"groups/{name}.hdr",
                       "exposure": float(info["exposure"]), "nominal_rgb": nominal,
                       "nominal_cct_k": None if cct_k is None else float(cct_k),
                       "recolourable": bool(g.get("recolourable", True))})
    if len(groups) > MAX_GROUPS:
        raise ValueError(f"lighting: {len(groups)} groups, the page composes at most {MAX_GROUPS}")
    from PIL import Image

    presets = []
    for p in lighting["presets"]:
        name = _safe_name(p["name"], "preset")
        unknown = set(p["groups"]) - names
        if unknown:
            raise ValueError(f"lighting: preset {name} names no group {sorted(unknown)}")
        state = {}
        for gname, s in p["groups"].items():
            cct_k = s.get("cct_k")
            state[gname] = {"dim": float(s["dim"]), "rgb": [float(v) for v in s["rgb"]],
                            "cct_k": None if cct_k is None else float(cct_k)}
        link_or_copy(Path(p["device_png"]), presets_dir / f"{name}.png")
        with Image.open(p["device_png"]) as im:
            dev = np.asarray(im.convert("RGB"))
        k = device_exposure(dev, hdrio.read_cd(Path(p["linear"]), env), gamma)
        presets.append({"name": name, "groups": state, "device_png": f"presets/{name}.png",
                        "exposure": k})
    if not presets:
        raise ValueError("lighting: no presets")
    ref = lighting.get("reference_preset", presets[0]["name"])
    by_name = {p["name"]: p for p in presets}
    if ref not in by_name:
        raise ValueError(f"lighting: reference_preset {ref} is no preset")
    return {"stage": lighting.get("stage", source_stage), "groups": groups, "presets": presets,
            "reference_preset": ref, "reference_exposure": by_name[ref]["exposure"],
            "cct_table": lighting.get("cct_table") or cct_table(),
            "log": bool(lighting.get("log", True))}


MAX_GROUPS = 14      # the fragment shader's texture units: 16 (WebGL 2's least) less map, lumMap


