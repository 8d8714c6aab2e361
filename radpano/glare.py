"""Glare where the participant looks: DGP, DGI, UGR, VCP and vertical illuminance for every
gaze direction of a grid, from the final stage's panorama, with no new rendering.

For each gaze direction (azimuth from +X counter-clockwise, as view.forward counts, and
elevation) and each eye, `eq2fish` (tools/) resamples that eye's half of the linear
panorama into a 180° angular fisheye (`-vta -vh 180 -vv 180`, each pixel the mean radiance
over its own solid angle, so a sun or lamp the stages conserve keeps its flux), and
Radiance's `evalglare -d` evaluates it. Each eye apart, not the cyclopean mean: the eyes
see a near source from points 6 cm apart, and each eye's picture is what that eye is
shown in the headset (the mean would halve a source only one eye sees past an edge).

Contract:
- `gaze_grid(step_deg, elevations_deg)`: the (azimuth, elevation) pairs, azimuths
  0, step, … below 360;
- `fisheye_size(width, resolution)`: the fisheye's N: the config's resolution, but no
  finer than the panorama holds (an eye's 180° spans width/2 pixels) and never under 128;
- `parse_evalglare(text)`: evalglare -d's output as {"metrics": {name: value},
  "sources": [{...}]}; anything else raises GlareError naming what it found;
- `fisheye_additions(samples, eye, azimuth, elevation, size)`: what the suns and small
  lamps the stages conserve (radpano/sunsplat.py's samples) add to each fisheye pixel,
  each sample's light in the pixel its direction falls in, over the pixel's solid angle;
- `evaluate(pano, eye, azimuth, elevation, ...)`: one row (eq2fish, with `samples` the
  conserved sources added by pixadd at the fisheye's own resolution, then evalglare);
- `write_table(rows, path)`, `read_table(path)`: glare.csv; `viewer_json(rows)`:
  glare.json for the viewer; `polar_plot(rows, path)`: DGP and Ev against azimuth;
- `source_rows(rows)`, `write_sources(rows, path)`: glare_sources.csv, one row a glare
  source of a gaze direction and eye, with its world azimuth and elevation;
  `source_map(rows, path)`: where the glare sources lie (world azimuth and elevation).
"""
from __future__ import annotations

import csv
import json
import math
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from radpano import sunsplat

COLUMNS = ["azimuth_deg", "elevation_deg", "eye", "dgp", "dgi", "ugr", "vcp", "ev_lx",
           "ev_direct_lx", "av_lum_cd_m2", "sources", "source_lum_cd_m2",
           "source_omega_sr"]
# evalglare -d's summary names → glare.csv's columns
SUMMARY = {"dgp": "dgp", "dgi": "dgi", "ugr": "ugr", "vcp": "vcp", "E_v": "ev_lx",
           "E_v_dir": "ev_direct_lx", "av_lum": "av_lum_cd_m2",
           "lum_sources": "source_lum_cd_m2", "omega_sources": "source_omega_sr"}
# evalglare -d's glare source table: its header's names → ours (a line a source). E_v,
# Edir and Max_Lum there are the whole picture's, repeated on every line; Eglare is the
# source's own illuminance at the eye, teta its angle from the view direction.
SOURCE_NAMES = {"No": "no", "pixels": "pixels", "x-pos": "x", "y-pos": "y",
                "L_s": "lum_cd_m2", "Omega_s": "omega_sr", "Posindx": "pos_index",
                "L_b": "lum_background", "L_t": "lum_task", "E_v": "picture_ev_lx",
                "Edir": "picture_ev_direct_lx", "Max_Lum": "picture_max_lum",
                "Sigma": "sigma_deg", "xdir": "xdir", "ydir": "ydir", "zdir": "zdir",
                "Eglare": "ev_lx", "Lveil_cie": "lveil_cie", "teta": "from_view_deg",
                "glare_zone": "glare_zone", "r_contrast": "r_contrast", "r_dgp": "r_dgp"}
SOURCE_NEEDED = ("lum_cd_m2", "omega_sr", "xdir", "ydir", "zdir", "ev_lx")
SOURCE_COLUMNS = ["azimuth_deg", "elevation_deg", "eye", "source", "source_azimuth_deg",
                  "source_elevation_deg", "from_gaze_deg", "lum_cd_m2", "omega_sr", "ev_lx"]
EYES = ("left", "right")


class GlareError(RuntimeError):
    """A gaze direction could not be evaluated."""


def gaze_grid(step_deg: float, elevations_deg: Sequence[float]) -> list[tuple[float, float]]:
    """(azimuth, elevation) in degrees for every azimuth step round and each elevation."""
    if not 0 < step_deg <= 360:
        raise GlareError(f"glare.azimuth_step_deg {step_deg}: must be in (0, 360]")
    n = round(360 / step_deg)
    if abs(n * step_deg - 360) > 1e-6:
        raise GlareError(f"glare.azimuth_step_deg {step_deg}: must divide 360")
    for e in elevations_deg:
        if not -89 <= e <= 89:
            raise GlareError(f"glare.elevations_deg {e}: must be within ±89")
    return [(round(i * step_deg, 6), float(e)) for e in elevations_deg for i in range(n)]


def fisheye_size(width: int, resolution: int) -> int:
    """The fisheye's side: `resolution`, no finer than the panorama's 180° (width / 2
    pixels), never under 128 (evalglare's source search needs the pixels)."""
    return max(128, min(int(resolution), width // 2))


def direction(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    return (math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e))


def parse_evalglare(text: str) -> dict[str, Any]:
    """evalglare -d's standard output: the glare sources' table (a count and a header
    line, then one line a source) and the summary line `name,name,...: value value ...`."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    summary = [ln for ln in lines if ":" in ln and ln.split(":", 1)[0].startswith("dgp")]
    if len(summary) != 1:
        raise GlareError(f"evalglare gave no summary line (dgp,...: ...) in {len(lines)} "
                         f"line(s): {text[-300:]!r}")
    names, values = summary[0].split(":", 1)
    names_ = [n.strip() for n in names.split(",")]
    vals = values.split()
    if len(vals) != len(names_):
        raise GlareError(f"evalglare's summary has {len(names_)} names and {len(vals)} "
                         f"values: {summary[0][:200]!r}")
    metrics = {n: float(v) for n, v in zip(names_, vals)}
    sources: list[dict[str, float]] = []
    head = [i for i, ln in enumerate(lines) if "No pixels" in ln]
    if head:
        words = lines[head[0]].split()
        count = int(float(words[0]))
        fields = [SOURCE_NAMES.get(w, w) for w in words[1:]]
        missing = [f for f in SOURCE_NEEDED if f not in fields]
        if missing:
            raise GlareError(f"evalglare's glare source header {lines[head[0]][:200]!r} "
                             f"lacks {', '.join(missing)}")
        for ln in lines[head[0] + 1:head[0] + 1 + count]:
            if ":" in ln:
                break
            try:
                w = [float(x) for x in ln.split()]
            except ValueError as exc:
                raise GlareError(f"evalglare's glare source line {ln[:120]!r}: {exc}") from exc
            if len(w) != len(fields):
                raise GlareError(f"evalglare's glare source line {ln[:120]!r} has {len(w)} "
                                 f"values, its header {len(fields)} names")
            sources.append(dict(zip(fields, w)))
        if len(sources) != count:
            raise GlareError(f"evalglare announced {count} glare source(s), listed "
                             f"{len(sources)}")
    return {"metrics": metrics, "sources": sources}


def fisheye_pixel_solid_angles(size: int, rows: np.ndarray | None = None,
                               cols: np.ndarray | None = None, sub: int = 8) -> np.ndarray:
    """Angular fisheye pixels' solid angles inside the 180° circle: (π/size)² times the
    mean over sub x sub stratified points of sin θ/θ (fisheye.h: the solid angle of du dv
    is (π/2)² sin θ/θ du dv), points beyond the circle counting 0 — the weights eq2fish
    averages its subsamples by. For the pixels (rows, cols) given (arrays of one shape),
    else the whole size x size picture; sub² points a pixel either way, so the memory is
    the pixels asked for times sub², never the whole picture's at a fine grid."""
    if rows is None or cols is None:
        rows, cols = np.mgrid[0:size, 0:size]
    rows, cols = np.asarray(rows), np.asarray(cols)
    f = (np.arange(sub) + 0.5) / sub
    dc, dr = np.meshgrid(f, f)
    u = (cols[..., None, None] + dc) * 2 / size - 1
    v = 1 - (rows[..., None, None] + dr) * 2 / size
    theta = np.hypot(u, v) * math.pi / 2
    w = np.where(theta <= math.pi / 2, np.sinc(theta / math.pi), 0.0)   # sin θ/θ
    return (math.pi / size) ** 2 * w.mean(axis=(-2, -1))


def fisheye_additions(samples: Mapping[str, Any], eye: str, azimuth_deg: float,
                      elevation_deg: float, size: int) -> dict[tuple[int, int], np.ndarray]:
    """(row, col) of the size x size fisheye looking along (azimuth, elevation), up +Z →
    the RGB radiance the conserved suns and small lamps add there: each of the eye's
    samples (radpano/sunsplat.py: a direction, the light the source adds along it, none
    below 0, and its solid angle) put in the fisheye pixel its direction falls in
    (fisheye.h's mapping inverted), their sum over the pixel's solid angle. So a source
    keeps its flux and its own size at the fisheye's resolution, as a direct render of the
    fisheye holds it, not the panorama pixels' and the stage filter's spread of it, which
    would lower its luminance and widen its solid angle (DGP's L²ω term)."""
    if abs(elevation_deg) > 89.0:
        raise GlareError(f"elevation {elevation_deg:g}: the conserved sources are added to "
                         "fisheyes within ±89° of the horizon only")
    d = np.array(direction(azimuth_deg, elevation_deg))
    right = np.cross(d, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, d)
    flux: dict[tuple[int, int], np.ndarray] = {}
    sources = [(s["eyes"][eye], np.full(len(s["eyes"][eye]["directions"]), s["omega_sr"]))
               for s in samples.get("suns", [])]
    sources += [(s["eyes"][eye], np.asarray(s["eyes"][eye]["omega"], dtype=float))
                for s in samples.get("lamps", [])]
    for e, omega in sources:
        w = np.asarray(e["directions"], dtype=float)
        w = w / np.linalg.norm(w, axis=1, keepdims=True)
        light = np.maximum(np.asarray(e["difference"], dtype=float), 0.0) * omega[:, None]
        cos = np.clip(w @ d, -1.0, 1.0)
        theta = np.arccos(cos)
        x, y = w @ right, w @ up
        lat = np.hypot(x, y)
        rho = theta / (math.pi / 2)
        ahead = (theta <= math.pi / 2) & (light.max(axis=1) > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            uu = np.where(lat > 0, rho * x / lat, 0.0)
            vv = np.where(lat > 0, rho * y / lat, 0.0)
        cols = np.clip(np.floor((uu + 1) * size / 2).astype(int), 0, size - 1)
        rows = np.clip(np.floor((1 - vv) * size / 2).astype(int), 0, size - 1)
        for r, c, q in zip(rows[ahead], cols[ahead], light[ahead]):
            key = (int(r), int(c))
            flux[key] = flux.get(key, 0.0) + q
    if not flux:
        return {}
    keys = list(flux)
    om = fisheye_pixel_solid_angles(size, np.array([k[0] for k in keys]),
                                    np.array([k[1] for k in keys]))
    out: dict[tuple[int, int], np.ndarray] = {}
    for (r, c), o in zip(keys, om):
        q = flux[(r, c)]
        if o <= 0:
            # a direction within 90° whose pixel holds only a sliver of the circle, too
            # thin for its sub x sub points: its light goes to the nearest pixel toward
            # the centre that holds some
            r, c, o = _inside_pixel(r, c, size)
        out[(r, c)] = out.get((r, c), 0.0) + q / o
    return out


def _inside_pixel(r: int, c: int, size: int) -> tuple[int, int, float]:
    """The pixel nearest (r, c) toward the centre with some of the circle in it, and its
    solid angle."""
    centre = (size - 1) / 2
    for t in np.linspace(0.0, 1.0, 2 * size):
        rr, cc = int(round(r + (centre - r) * t)), int(round(c + (centre - c) * t))
        o = float(fisheye_pixel_solid_angles(size, np.array(rr), np.array(cc)))
        if o > 0:
            return rr, cc, o
    raise GlareError(f"fisheye pixel ({r}, {c}) of {size}² has no pixel inside the circle")


def evaluate(pano: Path | str, eye: str, azimuth_deg: float, elevation_deg: float,
             forward_deg: float, size: int, tools: Path | str, env: Mapping[str, str],
             viewpoint: Sequence[float] = (0.0, 0.0, 0.0), options: Sequence[str] = (),
             keep: Path | str | None = None,
             samples: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One gaze direction of one eye: eq2fish's fisheye of `pano` (its centre column at
    forward_deg), evalglare -d on it; the row of glare.csv (and "source_list": the
    sources, world directions). `samples`: the conserved suns' and small lamps' samples
    (suns/samples.json), added to the fisheye at its own resolution by pixadd
    (fisheye_additions) — `pano` is then the stage without them (the nosun/ picture).
    `keep`: where to keep the fisheye (else a temporary file)."""
    with tempfile.TemporaryDirectory() as tmp:
        fish = Path(keep) if keep else Path(tmp) / "fish.hdr"
        raw = Path(tmp) / "raw.hdr" if samples else fish
        cmd = [str(Path(tools) / "eq2fish"), "-eye", eye, "-az", f"{azimuth_deg:g}",
               "-el", f"{elevation_deg:g}", "-azimuth", f"{forward_deg:g}", "-res", str(size),
               "-vp", *(f"{x:g}" for x in viewpoint), str(pano)]
        with open(raw, "wb") as fo:
            p = subprocess.run(cmd, stdout=fo, stderr=subprocess.PIPE, env=dict(env))
        if p.returncode != 0:
            raw.unlink(missing_ok=True)
            raise GlareError(f"eq2fish ({eye}, azimuth {azimuth_deg:g}, elevation "
                             f"{elevation_deg:g}) failed: {p.stderr.decode().strip()}")
        if samples:
            adds = fisheye_additions(samples, eye, azimuth_deg, elevation_deg, size)
            lst = Path(tmp) / "adds.txt"
            sunsplat.write_additions(lst, adds, f"{eye} eye, azimuth {azimuth_deg:g}, "
                                     f"elevation {elevation_deg:g}: the conserved sources")
            with open(fish, "wb") as fo:
                q = subprocess.run([str(Path(tools) / "pixadd"), str(lst), str(raw)],
                                   stdout=fo, stderr=subprocess.PIPE, env=dict(env))
            if q.returncode != 0:
                fish.unlink(missing_ok=True)
                raise GlareError(f"pixadd of the conserved sources to the {eye} eye's "
                                 f"fisheye at azimuth {azimuth_deg:g} failed: "
                                 f"{q.stderr.decode().strip()}")
        q = subprocess.run(["evalglare", "-d", *options, str(fish)], capture_output=True,
                           text=True, env=dict(env))
        if q.returncode != 0:
            raise GlareError(f"evalglare on the {eye} eye's fisheye at azimuth "
                             f"{azimuth_deg:g}, elevation {elevation_deg:g} failed "
                             f"({q.returncode}): {q.stderr.strip()[-300:]}")
        res = parse_evalglare(q.stdout)
    m = res["metrics"]
    row: dict[str, Any] = {"azimuth_deg": azimuth_deg, "elevation_deg": elevation_deg,
                           "eye": eye, "sources": len(res["sources"])}
    for name, col in SUMMARY.items():
        if name not in m:
            raise GlareError(f"evalglare's summary lacks {name}")
        row[col] = m[name]
    row["source_list"] = source_list(res["sources"])
    return row


def source_list(sources: Sequence[Mapping[str, float]]) -> list[dict[str, Any]]:
    """parse_evalglare's sources as rows and glare.json carry them: luminance, solid
    angle, world direction and the source's own illuminance at the eye."""
    return [{"lum_cd_m2": s["lum_cd_m2"], "omega_sr": s["omega_sr"],
             "direction": [s["xdir"], s["ydir"], s["zdir"]], "ev_lx": s["ev_lx"]}
            for s in sources]


def write_table(rows: Sequence[Mapping[str, Any]], path: Path | str) -> None:
    """glare.csv: one row a gaze direction and eye (COLUMNS), written whole, renamed."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k])
                        for k in COLUMNS})
    tmp.replace(path)


def read_table(path: Path | str) -> list[dict[str, Any]]:
    with open(path, newline="") as f:
        return [{k: (v if k == "eye" else float(v)) for k, v in r.items()}
                for r in csv.DictReader(f)]


def viewer_json(rows: Sequence[Mapping[str, Any]], stage: str, size: int,
                forward_deg: float, viewpoint: Sequence[float]) -> dict[str, Any]:
    """glare.json for the viewer: each eye's grid of gaze directions (azimuth from +X
    counter-clockwise; the panorama's centre column faces forward_deg) with DGP, Ev and
    the glare sources' directions (world, unit)."""
    out: dict[str, Any] = {"stage": stage, "fisheye": size, "metric": "evalglare -d",
                           "forward_deg": forward_deg, "viewpoint": list(viewpoint),
                           "eyes": {}}
    for r in rows:
        out["eyes"].setdefault(r["eye"], []).append(
            {"azimuth_deg": r["azimuth_deg"], "elevation_deg": r["elevation_deg"],
             "dgp": r["dgp"], "ev_lx": r["ev_lx"], "ugr": r["ugr"], "dgi": r["dgi"],
             "sources": r.get("source_list", [])})
    return out


def write_json(doc: Mapping[str, Any], path: Path | str) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(path)


def polar_plot(rows: Sequence[Mapping[str, Any]], path: Path | str, title: str) -> None:
    """DGP and Ev against the gaze azimuth, each eye and elevation a line (polar axes,
    azimuth counter-clockwise from +X at the right, as the model's plan is drawn)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, subplot_kw={"projection": "polar"}, figsize=(10, 5))
    keys = sorted({(r["eye"], r["elevation_deg"]) for r in rows})
    for ax, col, label in ((axes[0], "dgp", "DGP"), (axes[1], "ev_lx", "Ev (lx)")):
        for eye, el in keys:
            mine = sorted((r for r in rows if r["eye"] == eye and r["elevation_deg"] == el),
                          key=lambda r: r["azimuth_deg"])
            th = [math.radians(r["azimuth_deg"]) for r in mine]
            v = [r[col] for r in mine]
            if mine:
                th.append(th[0])
                v.append(v[0])
            ax.plot(th, v, marker="o", ms=3, label=f"{eye} eye, elevation {el:g}°")
        if col == "dgp":
            for lim, name in ((0.35, "perceptible"), (0.40, "disturbing"),
                              (0.45, "intolerable")):
                ax.plot([t / 90 * math.pi for t in range(181)], [lim] * 181, lw=0.6,
                        ls="--", color="grey")
                ax.text(math.radians(100), lim, name, fontsize=7, color="grey")
        ax.set_title(label)
    axes[1].legend(loc="lower left", bbox_to_anchor=(-0.35, -0.2), fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    tmp = Path(path).with_name(Path(path).name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def source_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Every glare source of every gaze direction and eye (rows carry "source_list"): its
    world azimuth (from +X, counter-clockwise, as the gaze's) and elevation, its angle from
    the gaze, luminance, solid angle and its own illuminance at the eye."""
    out = []
    for r in rows:
        g = direction(r["azimuth_deg"], r["elevation_deg"])
        for i, s in enumerate(r.get("source_list", []), start=1):
            x, y, z = s["direction"]
            n = math.sqrt(x * x + y * y + z * z)
            if n == 0:
                raise GlareError(f"glare source {i} of azimuth {r['azimuth_deg']:g}, "
                                 f"elevation {r['elevation_deg']:g} ({r['eye']} eye) has "
                                 "no direction")
            cos = (x * g[0] + y * g[1] + z * g[2]) / n
            out.append({"azimuth_deg": r["azimuth_deg"], "elevation_deg": r["elevation_deg"],
                        "eye": r["eye"], "source": i,
                        "source_azimuth_deg": math.degrees(math.atan2(y, x)) % 360.0,
                        "source_elevation_deg": math.degrees(math.asin(max(-1.0, min(
                            1.0, z / n)))),
                        "from_gaze_deg": math.degrees(math.acos(max(-1.0, min(1.0, cos)))),
                        "lum_cd_m2": s["lum_cd_m2"], "omega_sr": s["omega_sr"],
                        "ev_lx": s["ev_lx"]})
    return out


def write_sources(rows: Sequence[Mapping[str, Any]], path: Path | str) -> None:
    """glare_sources.csv (SOURCE_COLUMNS) of source_rows(rows), written whole, renamed."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SOURCE_COLUMNS)
        w.writeheader()
        for r in source_rows(rows):
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    tmp.replace(path)


def source_map(rows: Sequence[Mapping[str, Any]], path: Path | str, title: str,
               forward_deg: float = 0.0) -> None:
    """Where the glare sources lie: each source of each gaze direction a disc at its world
    azimuth (decreasing to the right, as the panorama is laid out: forward_deg, the
    azimuth its centre column faces, in the middle; azimuths from +X counter-clockwise)
    and elevation, its area growing with the log of its solid angle (a sun's
    1e-4 sr beside a window's 0.5 sr), its colour its luminance (log scale); one panel an
    eye, the brightest drawn on top. A source seen from several gazes is drawn once for
    each."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    src = source_rows(rows)
    eyes = sorted({r["eye"] for r in rows})
    fig, axes = plt.subplots(len(eyes), 1, figsize=(10, 2.9 * len(eyes) + 0.6),
                             squeeze=False)
    lums = [s["lum_cd_m2"] for s in src if s["lum_cd_m2"] > 0]
    norm = None
    if lums:
        # a decade at least, centred on the range, so that a scene whose sources all
        # have one luminance (the office's panels, 2 025–2 045 cd/m²) gets readable ticks
        lo, hi = min(lums), max(lums)
        pad = math.sqrt(max(1.0, 10.0 * lo / hi))
        norm = LogNorm(lo / pad, hi * pad)
    omegas = [s["omega_sr"] for s in src if s["omega_sr"] > 0]
    lo_w = math.log10(min(omegas)) if omegas else 0.0
    span_w = max(math.log10(max(omegas)) - lo_w, 1e-9) if omegas else 1.0
    sc = None
    for ax, eye in zip(axes[:, 0], eyes):
        # the brightest drawn last, on top
        mine = sorted((s for s in src if s["eye"] == eye), key=lambda s: s["lum_cd_m2"])
        if mine:
            size = [20 + 280 * (math.log10(max(s["omega_sr"], 1e-30)) - lo_w) / span_w
                    for s in mine]
            sc = ax.scatter([(s["source_azimuth_deg"] - forward_deg + 180) % 360 - 180
                             for s in mine],
                            [s["source_elevation_deg"] for s in mine], s=size,
                            c=[max(s["lum_cd_m2"], 1e-9) for s in mine], cmap="plasma",
                            norm=norm, alpha=0.7, edgecolors="k", linewidths=0.4)
        ax.set_xlim(180, -180)
        ax.set_ylim(-90, 90)
        ax.set_xticks(range(-180, 181, 45))
        ax.set_xticklabels([f"{(forward_deg + t) % 360:g}" for t in range(-180, 181, 45)])
        ax.set_yticks(range(-90, 91, 45))
        ax.grid(lw=0.3)
        n_dirs = len({(r["azimuth_deg"], r["elevation_deg"]) for r in rows
                      if r["eye"] == eye})
        ax.set_title(f"{eye} eye: {len(mine)} glare source(s) over {n_dirs} gaze "
                     "directions (disc area: log solid angle)", fontsize=9)
        ax.set_ylabel("elevation (°)")
    axes[-1, 0].set_xlabel("azimuth (°, from +X counter-clockwise)")
    if sc is not None:
        fig.colorbar(sc, ax=axes[:, 0].tolist(), label="source luminance (cd/m²)")
    fig.suptitle(title)
    tmp = Path(path).with_name(Path(path).name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
