"""A headset's profile (config/devices/<name>.yaml) and the sizes and tone-mapping flags it
gives. Nothing here prints or exits; a missing or malformed profile raises DeviceError."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent


class DeviceError(ValueError):
    """A device profile that is missing or malformed."""


def load_device(name: str, root: Path = ROOT) -> dict[str, Any]:
    """config/devices/<name>.yaml, checked against config/devices/schema.json."""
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


def device_flags(dev: dict[str, Any]) -> str:
    """normtiff/devtone flags for a device: primaries and white, Lmax, gamma."""
    prim = " ".join(f"{v:g}" for v in [*dev["primaries"], *dev["white"]])
    return f"-p {prim} -u {dev['lmax_cd_m2']:g} -g {dev['gamma']:g}"
