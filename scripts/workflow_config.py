"""Helpers the Snakefile uses to turn the config and a scene description into rule inputs."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
SCENE_KEYS = {"name", "description", "files", "luminaire", "viewpoint", "points"}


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
    unknown = sc.keys() - SCENE_KEYS
    if unknown:
        raise SceneError(f"scene '{name}': {path} has unknown key(s) {', '.join(sorted(unknown))}")
    lum = sc["luminaire"]
    if not isinstance(lum, dict) or not {"ies", "cct_k", "positions"} <= lum.keys():
        raise SceneError(f"scene '{name}': luminaire needs ies, cct_k and positions")
    if not lum["positions"] or any(len(p) != 3 for p in lum["positions"]):
        raise SceneError(f"scene '{name}': luminaire.positions must be a list of [x, y, z]")
    if len(sc["viewpoint"]) != 3:
        raise SceneError(f"scene '{name}': viewpoint must be [x, y, z], got {sc['viewpoint']}")
    files = [*sc["files"], lum["ies"], sc["points"]]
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
    """The config's rtrace block as a command-line fragment, in a stable order."""
    return " ".join(f"-{k} {v}" for k, v in opts.items())
