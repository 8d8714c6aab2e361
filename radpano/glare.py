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
- `evaluate(pano, eye, azimuth, elevation, ...)`: one row (eq2fish, then evalglare);
- `write_table(rows, path)`, `read_table(path)`: glare.csv; `viewer_json(rows)`:
  glare.json for the viewer; `polar_plot(rows, path)`: DGP and Ev against azimuth.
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

COLUMNS = ["azimuth_deg", "elevation_deg", "eye", "dgp", "dgi", "ugr", "vcp", "ev_lx",
           "ev_direct_lx", "av_lum_cd_m2", "sources", "source_lum_cd_m2",
           "source_omega_sr"]
# evalglare -d's summary names → glare.csv's columns
SUMMARY = {"dgp": "dgp", "dgi": "dgi", "ugr": "ugr", "vcp": "vcp", "E_v": "ev_lx",
           "E_v_dir": "ev_direct_lx", "av_lum": "av_lum_cd_m2",
           "lum_sources": "source_lum_cd_m2", "omega_sources": "source_omega_sr"}
SOURCE_FIELDS = ["no", "pixels", "x", "y", "lum_cd_m2", "omega_sr", "pos_index",
                 "lum_background", "lum_task", "ev_lx", "ev_direct_lx", "max_lum",
                 "sigma_deg", "xdir", "ydir", "zdir"]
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
        count = int(float(lines[head[0]].split()[0]))
        for ln in lines[head[0] + 1:head[0] + 1 + count]:
            if ":" in ln:
                break
            try:
                w = [float(x) for x in ln.split()]
            except ValueError as exc:
                raise GlareError(f"evalglare's glare source line {ln[:120]!r}: {exc}") from exc
            sources.append(dict(zip(SOURCE_FIELDS, w)))
        if len(sources) != count:
            raise GlareError(f"evalglare announced {count} glare source(s), listed "
                             f"{len(sources)}")
    return {"metrics": metrics, "sources": sources}


def evaluate(pano: Path | str, eye: str, azimuth_deg: float, elevation_deg: float,
             forward_deg: float, size: int, tools: Path | str, env: Mapping[str, str],
             viewpoint: Sequence[float] = (0.0, 0.0, 0.0), options: Sequence[str] = (),
             keep: Path | str | None = None) -> dict[str, Any]:
    """One gaze direction of one eye: eq2fish's fisheye of `pano` (its centre column at
    forward_deg), evalglare -d on it; the row of glare.csv (and "source_list": the
    sources, world directions). `keep`: where to keep the fisheye (else a temporary
    file)."""
    with tempfile.TemporaryDirectory() as tmp:
        fish = Path(keep) if keep else Path(tmp) / "fish.hdr"
        cmd = [str(Path(tools) / "eq2fish"), "-eye", eye, "-az", f"{azimuth_deg:g}",
               "-el", f"{elevation_deg:g}", "-azimuth", f"{forward_deg:g}", "-res", str(size),
               "-vp", *(f"{x:g}" for x in viewpoint), str(pano)]
        with open(fish, "wb") as fo:
            p = subprocess.run(cmd, stdout=fo, stderr=subprocess.PIPE, env=dict(env))
        if p.returncode != 0:
            fish.unlink(missing_ok=True)
            raise GlareError(f"eq2fish ({eye}, azimuth {azimuth_deg:g}, elevation "
                             f"{elevation_deg:g}) failed: {p.stderr.decode().strip()}")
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
    row["source_list"] = [{"lum_cd_m2": s["lum_cd_m2"], "omega_sr": s["omega_sr"],
                           "direction": [s["xdir"], s["ydir"], s["zdir"]],
                           "ev_direct_lx": s["ev_direct_lx"]} for s in res["sources"]]
    return row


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
