"""Helpers the Snakefile uses to turn the config and a scene description into rule inputs."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
SCENE_KEYS = {"name", "description", "files", "viewpoint", "points"}
OPTIONAL_SCENE_KEYS = {"luminaire"}  # without it the scene's own files hold every source


class SceneError(ValueError):
    """A scene description that is missing, malformed or names missing files."""


def load_scene(name: str, root: Path = ROOT) -> dict[str, Any]:
    """scenes/<name>/scene.yaml, with every file it names checked to exist."""
    folder = root / "scenes" / name
    path = folder / "scene.yaml"
    if not path.is_file():
        raise SceneError(f"scene '{name}': {path} does not exist")
    try:
        sc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise SceneError(f"scene '{name}': {path} is not valid YAML: {exc}") from exc
    if not isinstance(sc, dict):
        raise SceneError(f"scene '{name}': {path} must be a mapping")
    missing = SCENE_KEYS - sc.keys()
    if missing:
        raise SceneError(f"scene '{name}': {path} lacks key(s) {', '.join(sorted(missing))}")
    unknown = sc.keys() - SCENE_KEYS - OPTIONAL_SCENE_KEYS
    if unknown:
        raise SceneError(f"scene '{name}': {path} has unknown key(s) {', '.join(sorted(unknown))}")
    lum = sc.setdefault("luminaire", None)
    if lum is not None:
        if not isinstance(lum, dict) or not {"ies", "cct_k", "positions"} <= lum.keys():
            raise SceneError(f"scene '{name}': luminaire needs ies, cct_k and positions")
        if (not isinstance(lum["positions"], list) or not lum["positions"]
                or any(not isinstance(p, list) or len(p) != 3 for p in lum["positions"])):
            raise SceneError(f"scene '{name}': luminaire.positions must be a list of [x, y, z]")
    if not isinstance(sc["viewpoint"], list) or len(sc["viewpoint"]) != 3:
        raise SceneError(f"scene '{name}': viewpoint must be [x, y, z], got {sc['viewpoint']}")
    files = [*sc["files"], *([lum["ies"]] if lum else []), sc["points"]]
    for f in files:
        if not (folder / f).is_file():
            raise SceneError(f"scene '{name}': file '{f}' named in {path} does not exist")
    sc["dir"] = str(folder)
    sc["paths"] = [str(folder / f) for f in sc["files"]]
    return sc


def config_error(config: dict[str, Any], schema_path: Path) -> str:
    """A one-line description of the first schema violation: the key path and the problem."""
    import json

    import jsonschema

    schema = json.loads(Path(schema_path).read_text())
    err = jsonschema.exceptions.best_match(
        jsonschema.Draft202012Validator(schema).iter_errors(config))
    if err is None:
        return "config: invalid (no schema error found)"
    where = ".".join(str(p) for p in err.absolute_path) or "(top level)"
    return f"config: ValidationError at {where}: {err.message}"


def rtrace_options(opts: dict[str, Any]) -> str:
    """The config's rtrace block as a command-line fragment, in a stable order
    (booleans as Radiance's switches: u: false -> -u-)."""
    return " ".join(f"-{k}{'+' if v else '-'}" if isinstance(v, bool) else f"-{k} {v}"
                    for k, v in opts.items())


class DeviceError(ValueError):
    """A device profile that is missing or malformed."""


def load_device(name: str, root: Path = ROOT) -> dict[str, Any]:
    """config/devices/<name>.yaml, checked against config/devices/schema.json."""
    import json

    import jsonschema

    path = root / "config" / "devices" / f"{name}.yaml"
    if not path.is_file():
        have = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise DeviceError(f"device '{name}': {path} does not exist (have: {', '.join(have)})")
    dev = yaml.safe_load(path.read_text())
    schema = json.loads((path.parent / "schema.json").read_text())
    err = jsonschema.exceptions.best_match(
        jsonschema.Draft202012Validator(schema).iter_errors(dev))
    if err is not None:
        where = ".".join(str(p) for p in err.absolute_path) or "(top level)"
        raise DeviceError(f"device '{name}': {path}: {where}: {err.message}")
    return dev


def device_panorama(dev: dict[str, Any]) -> tuple[int, int]:
    """Full panorama size for a device: horizontal px/degree × 360, capped, square, even."""
    w = round(dev["per_eye_px"][0] / dev["fov_deg"][0] * 360)
    side = min(w, *dev["max_panorama_px"])
    side -= side % 2
    return side, side


def output_size(output: dict[str, Any], dev: dict[str, Any]) -> tuple[int, int]:
    """The configured panorama size: explicit width/height, else the device's × scale."""
    if "width" in output:
        return int(output["width"]), int(output["height"])
    w, h = device_panorama(dev)
    scale = float(output.get("scale", 1.0))
    w2 = max(2, round(w * scale / 2) * 2)
    h2 = max(2, round(h * scale / 2) * 2)
    return w2, h2


def tile_ranges(height: int, tiles: int) -> list[tuple[int, int]]:
    """Contiguous row ranges [y0, y1) covering 0..height, as equal as possible."""
    n = max(1, min(tiles, height))
    edges = [round(i * height / n) for i in range(n + 1)]
    return list(zip(edges[:-1], edges[1:]))


def device_flags(dev: dict[str, Any]) -> str:
    """normtiff/devtone flags for a device: primaries and white, Lmax, gamma."""
    prim = " ".join(f"{v:g}" for v in [*dev["primaries"], *dev["white"]])
    return f"-p {prim} -u {dev['lmax_cd_m2']:g} -g {dev['gamma']:g}"
