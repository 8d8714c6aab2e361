"""Helpers the Snakefile uses to turn the config and a scene description into rule inputs."""
from __future__ import annotations

import copy
import math
import os
import re
from pathlib import Path
from typing import Any

import yaml

from radpano import poles

ROOT = Path(__file__).resolve().parent.parent
SCENE_KEYS = {"name", "description", "files", "viewpoint"}
# luminaire: without it the scene's own files hold every source; points: without them
# nothing is calibrated (k = 1); forward: where the panorama's centre column looks
OPTIONAL_SCENE_KEYS = {"luminaire", "points", "forward"}


class SceneError(ValueError):
    """A scene description that is missing, malformed or names missing files."""


def resolve_scene(spec: str, root: Path = ROOT, cwd: Path | None = None) -> tuple[str, Path]:
    """What a config `scene:` names: ("bundled" | "yaml" | "rif", the scene.yaml or .rif).

    A bundled name (scenes/<name>/scene.yaml under the project) comes first; otherwise a
    path, relative to `cwd` (the working directory): a .rif, a scene.yaml, or a folder
    holding one."""
    bundled = root / "scenes" / spec / "scene.yaml"
    if not spec.startswith(("/", ".", "~")) and bundled.is_file():
        return "bundled", bundled
    p = Path(spec).expanduser()
    p = Path(os.path.abspath(p if p.is_absolute() else Path(cwd or Path.cwd()) / p))
    if p.suffix == ".rif":
        if not p.is_file():
            raise SceneError(f"scene '{spec}': the .rif {p} does not exist")
        return "rif", p
    if p.is_dir():
        if not (p / "scene.yaml").is_file():
            raise SceneError(f"scene '{spec}': the folder {p} holds no scene.yaml (nor is "
                             f"it a bundled scene under {root / 'scenes'})")
        return "yaml", p / "scene.yaml"
    if p.is_file() and p.suffix in (".yaml", ".yml"):
        return "yaml", p
    have = sorted(str(q.parent.relative_to(root / "scenes"))
                  for q in (root / "scenes").glob("**/scene.yaml"))
    raise SceneError(f"scene '{spec}' does not exist: neither a bundled scene "
                     f"({', '.join(have)}) nor a .rif, scene.yaml or scene folder at {p}")


SCENE_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*(/[A-Za-z0-9_][A-Za-z0-9_.+-]*)*$")


def _check_name(name: Any, where: str) -> str:
    if not isinstance(name, str) or not SCENE_NAME.match(name) or ".." in name.split("/"):
        raise SceneError(f"{where}: scene name {name!r} cannot name a results/ folder "
                         "(letters, digits, _ . + - and / between parts)")
    return name


def parse_forward(value: Any, where: str) -> list[float] | None:
    """A forward direction as [x, y, z] (an azimuth in degrees from +X, counter-clockwise
    seen from above, or a vector); None when not given."""
    if value is None:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise SceneError(f"{where}: forward azimuth {value} is not finite")
        a = math.radians(float(value))
        return [math.cos(a), math.sin(a), 0.0]
    if (isinstance(value, list) and len(value) == 3
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
            and all(math.isfinite(x) for x in value)):
        if math.hypot(value[0], value[1]) < 1e-9:
            raise SceneError(f"{where}: forward {value} has no horizontal part (a panorama "
                             "faces a direction round the vertical Z axis)")
        return [float(x) for x in value]
    raise SceneError(f"{where}: forward must be an azimuth in degrees or [x, y, z], got "
                     f"{value!r}")


def forward_azimuth(forward: list[float] | None) -> float:
    """The azimuth (degrees from +X, counter-clockwise) of a forward direction; 0 = +X."""
    if forward is None:
        return 0.0
    return math.degrees(math.atan2(forward[1], forward[0]))


def load_scene(spec: str, root: Path = ROOT, cwd: Path | None = None,
               view: str | None = None) -> dict[str, Any]:
    """The scene `spec` names (resolve_scene), with every file it names checked to exist.

    A scene.yaml gives name, description, files, viewpoint and optionally points,
    luminaire and forward; a .rif (radpano.rif) gives its files, view, zone and options;
    `view` chooses a .rif's named view."""
    kind, path = resolve_scene(spec, root, cwd)
    if kind == "rif":
        return _rif_scene(spec, path, view)
    name = spec
    folder = path.parent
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
    if kind == "yaml":
        name = _check_name(sc["name"], f"{path}")
    lum = sc.setdefault("luminaire", None)
    sc.setdefault("points", None)
    if lum is not None:
        if not isinstance(lum, dict) or not {"ies", "cct_k", "positions"} <= lum.keys():
            raise SceneError(f"scene '{name}': luminaire needs ies, cct_k and positions")
        if (not isinstance(lum["positions"], list) or not lum["positions"]
                or any(not isinstance(p, list) or len(p) != 3 for p in lum["positions"])):
            raise SceneError(f"scene '{name}': luminaire.positions must be a list of [x, y, z]")
    if not isinstance(sc["viewpoint"], list) or len(sc["viewpoint"]) != 3:
        raise SceneError(f"scene '{name}': viewpoint must be [x, y, z], got {sc['viewpoint']}")
    sc["forward"] = parse_forward(sc.get("forward"), f"scene '{name}': {path}")
    files = [*sc["files"], *([lum["ies"]] if lum else []),
             *([sc["points"]] if sc["points"] else [])]
    for f in files:
        if not (folder / f).is_file():
            raise SceneError(f"scene '{name}': file '{f}' named in {path} does not exist")
    sc["name"] = name
    sc["dir"] = str(folder)
    sc["paths"] = [str(folder / f) for f in sc["files"]]
    sc["zone"] = None
    sc["rif"] = None
    sc["source"] = str(path)
    return sc


def _rif_scene(spec: str, path: Path, view: str | None) -> dict[str, Any]:
    """A .rif as a scene description (radpano.rif): no points, no luminaire."""
    from radpano import rif as riflib

    try:
        r = riflib.load_rif(path, view)
    except riflib.RifError as exc:
        raise SceneError(f"scene '{spec}': {exc}") from exc
    name = _check_name(r.name, f"scene '{spec}'")
    return {"name": name, "description": f"imported from {path}", "files": r.files,
            "viewpoint": r.viewpoint, "points": None, "luminaire": None,
            "forward": r.forward, "dir": str(path.parent),
            "paths": [str(path.parent / f) for f in r.inputs], "zone": r.zone,
            "rif": {"path": str(path), "view": r.view_name, "render": r.render,
                    "quality": r.quality, "illum": r.illum, "notes": r.notes},
            "source": str(path)}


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


def headset_config(config: dict[str, Any]) -> dict[str, Any]:
    """The config of the headset target's run (the Snakefile's module of itself): this one
    at headset.output's size and headset.tiles (null: the same tiles), in
    results/<scene>/<headset.folder>/, stage T, the EXR and the viewer of headset.stage
    alone."""
    hs = config["headset"]
    out = copy.deepcopy(config)
    out["output"] = copy.deepcopy(hs["output"])
    if hs["tiles"] is not None:
        out["tiles"] = hs["tiles"]
    out["run"] = {"folder": hs["folder"], "final_stage": hs["stage"],
                  "viewer_stages": [hs["stage"]]}
    return out


def tile_ranges(height: int, tiles: int) -> list[tuple[int, int]]:
    """Contiguous row ranges [y0, y1) covering 0..height, as equal as possible."""
    n = max(1, min(tiles, height))
    edges = [round(i * height / n) for i in range(n + 1)]
    return list(zip(edges[:-1], edges[1:]))


def overture_parts(height: int, parts: int, bands: int = 4) -> list[list[tuple[int, int]]]:
    """The overture's rows split among `parts` rtrace processes: each eye's rows (the top
    and bottom halves of the over-under picture) cut into `bands` x parts bands, band b of
    either eye to part b mod parts, so each part sees the same bands from both eyes (their
    surfaces' ambient values shared within it) and a spread of the sphere (the parts'
    costs alike). Fewer parts where an eye has fewer rows than parts. Row ranges [y0, y1)."""
    eye = height // 2
    n = max(1, min(parts, eye))
    cuts = tile_ranges(eye, n * bands)
    out: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for offset in (0, eye):
        for b, (y0, y1) in enumerate(cuts):
            out[b % n].append((offset + y0, offset + y1))
    return out


def device_flags(dev: dict[str, Any]) -> str:
    """normtiff/devtone flags for a device: primaries and white, Lmax, gamma."""
    prim = " ".join(f"{v:g}" for v in [*dev["primaries"], *dev["white"]])
    return f"-p {prim} -u {dev['lmax_cd_m2']:g} -g {dev['gamma']:g}"


def plan_model(sc: dict[str, Any]) -> dict[str, Any]:
    """What the plan takes from a scene imported from a .rif (policy.make_plan's `model`):
    {} for a scene.yaml."""
    r = sc.get("rif")
    if not r:
        return {}
    return {"name": Path(r["path"]).name, "path": r["path"], "view": r["view"],
            "render": r["render"], "quality": r["quality"], "zone": sc["zone"],
            "notes": r["notes"]}


def follow_forward(areas: dict[str, list[float]],
                   azimuth_deg: float) -> dict[str, list[float]]:
    """Study areas given for a panorama facing +X, moved to stay on the same things in one
    whose centre column faces azimuth_deg: x shifts by azimuth/360 of the width (a thing at
    a fixed azimuth moves right as the forward direction turns counter-clockwise), wrapped
    round the seam; an area the seam would cut is kept whole against the right edge."""
    out: dict[str, list[float]] = {}
    for name, (x0, y0, x1, y1) in areas.items():
        w = x1 - x0
        nx0 = (x0 + azimuth_deg / 360.0) % 1.0 if azimuth_deg else x0
        if nx0 + w > 1.0:
            nx0 = 1.0 - w
        out[name] = [nx0, y0, nx0 + w, y1]
    return out


def ray_command(raygen: str, tools: str, w: int, h: int, y0: int, y1: int, jitter: float,
                vp: list[float], view: dict[str, Any], seed: int,
                azimuth: float = 0.0, pole: poles.Pole = None) -> tuple[str, str]:
    """The shell command of the rays for rows y0..y1-1 of a w x h stereo picture from vp,
    and their format letter for rtrace's -f option (f: binary float, a: text).

    raygen "eqrays": build/bin/eqrays (jittered: -j, -seed); "cal": Radiance's reference
    path, cnt | rcalc with view360stereo.cal (jittered: the paper's equation (1), in
    cal/view360stereo_jitter.cal), rcalc's `cond` keeping the tile's rows. A forward
    azimuth other than 0 (+X) turns the panorama about Z on both: eqrays' -az, the cal
    files' azimuth redefined with AZ0 added (the same double operations, so eqrays -compat
    -az gives the cal's rays exactly); with 0 the commands are as they always were. A pole
    merge (view.pole_merge, radpano/poles.py): eqrays' -pole, the cal files' EY redefined
    as that times FADE (eqrays -compat -pole gives the same rays)."""
    if raygen == "eqrays":
        az = f" -az {azimuth:.17g}" if azimuth else ""
        cmd = (f"{tools}/eqrays -x {w} -y {h} -vp {vp[0]} {vp[1]} {vp[2]}{az} "
               f"-ipd {view['ipd']} -ex {view['ex']} -ez {view['ez']} -rows {y0} {y1}"
               f"{poles.eqrays_option(pole)}")
        jit = f" -j {jitter} -seed {seed}" if jitter else ""
        return f"{cmd}{jit} -ff", "f"
    cal = "view360stereo_jitter.cal" if jitter else "view360stereo.cal"
    e = (f"XD:{w};YD:{h};X:{vp[0]};Y:{vp[1]};Z:{vp[2]};"
         f"IPD:{view['ipd']};EX:{view['ex']};EZ:{view['ez']}")
    if jitter:
        e += f";J:{jitter / 2}"
    if azimuth:
        e += f";AZ0:{azimuth:.17g}*PI/180;{'az' if jitter else 'azimut'}=2*PI/XD*px+AZ0"
    e += poles.cal_expressions(pole, "alt" if jitter else "altitude")
    if (y0, y1) != (0, h):
        e += f";cond=if($1-{y0}+.5,{y1}-.5-$1,-1)"
    return f"cnt {h} {w} | rcalc -f {cal} -e '{e}'", "a"
