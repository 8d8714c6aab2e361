"""What a job cost: its exact CPU file and its Snakemake benchmark.

Contract: `read_cpu` reads a job's CPU file (rules/common.smk's TIMED: bash's `time` of
the whole pipeline, 'wall user sys'), `read_benchmark` the last row of its Snakemake
benchmark TSV, `job_cost` both for a job, given the folders of the two. A missing file
raises FileNotFoundError and a malformed one ValueError, each naming the file and what is
wrong. `picture_cost` prices a stage or sweep picture from its jobs (rules/common.smk's
ERROR_PARAMS), `write_timings` tabulates every benchmark of a folder.

Cost of a picture = its lighting (the calibrated octree's photon map, when the plan has
one; `lighting_jobs`) + the overture + every tile of its render + its filter: CPU and wall
seconds from each job's CPU file, summed; max_rss the largest of their benchmark files.
Rays are primary rays (the overture's and the render's; ambient rays are not counted).
An adaptive render (stage F) traces as many rays as its passes listed: `rays_files` names,
per render, a file holding that count (rules/adaptive.smk).
"""
from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any


def read_benchmark(path: str) -> dict[str, float]:
    """The last row of a Snakemake benchmark TSV: cpu_time, s, max_rss."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"benchmark {path} is missing (was its job run in this "
                                "work directory?)")
    with open(p, newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    if not rows:
        raise ValueError(f"benchmark {path} has no rows")
    row = rows[-1]

    def num(key: str) -> float:
        v = row.get(key, "NA")
        return float(v) if v not in ("NA", "", None) else math.nan

    return {"cpu_time": num("cpu_time"), "s": num("s"), "max_rss": num("max_rss")}


def read_cpu(path: str) -> dict[str, float]:
    """A job's exact cost from its CPU file (rules/common.smk TIMED: bash's `time` of the
    whole pipeline): wall seconds and user + system CPU seconds."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"CPU file {path} is missing (was its job run in this work "
                                "directory?)")
    fields = p.read_text().split()
    if len(fields) != 3:
        raise ValueError(f"CPU file {path}: expected 'wall user sys', got {fields!r}")
    wall, user, system = map(float, fields)
    return {"s": wall, "cpu_time": user + system}


def read_count(path: str) -> int:
    """The one non-negative integer a file holds (an adaptive render's ray count)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"ray count {path} is missing (was its job run in this work "
                                "directory?)")
    text = p.read_text().strip()
    if not text.isdigit():
        raise ValueError(f"ray count {path}: expected one non-negative integer, got {text!r}")
    return int(text)


def job_cost(cpu_dir: str, bench_dir: str, job: str | None) -> dict[str, float]:
    """A job's cpu_time and s from its exact CPU file (<cpu_dir>/<job>.txt), max_rss from
    its Snakemake benchmark (<bench_dir>/<job>.tsv); no job, no cost."""
    if job is None:
        return {"cpu_time": 0.0, "s": 0.0, "max_rss": 0.0}
    return {**read_cpu(f"{cpu_dir}/{job}.txt"),
            "max_rss": read_benchmark(f"{bench_dir}/{job}.tsv")["max_rss"]}


def picture_cost(entry: Mapping[str, Any], p: Mapping[str, Any]) -> dict[str, float]:
    """What one picture cost (the module's contract): entry names its render and filter
    job; p holds cpu_dir, bench_dir, overture_rays, lighting_jobs, render_jobs (by
    render), render_sizes, size."""
    def cost(job: str | None) -> dict[str, float]:
        return job_cost(p["cpu_dir"], p["bench_dir"], job)

    over = cost("overture")
    for job in p.get("lighting_jobs", []):           # the photon map: shared, like the overture
        extra = cost(job)
        over = {"cpu_time": over["cpu_time"] + extra["cpu_time"], "s": over["s"] + extra["s"],
                "max_rss": max(over["max_rss"], extra["max_rss"])}
    tiles = [cost(job) for job in p["render_jobs"][entry["render"]]]
    filt = cost(entry.get("filter_job"))
    render_cpu = over["cpu_time"] + sum(t["cpu_time"] for t in tiles)
    w, h = p["size"]
    rays_file = p.get("rays_files", {}).get(entry["render"])
    if rays_file is not None:
        rays = p["overture_rays"] + read_count(rays_file)
    else:
        rw, rh = p["render_sizes"][entry["render"]]
        rays = p["overture_rays"] + rw * rh
    return {"cpu_s": render_cpu + filt["cpu_time"], "render_cpu_s": render_cpu,
            "filter_cpu_s": filt["cpu_time"],
            "wall_s": over["s"] + sum(t["s"] for t in tiles) + filt["s"],
            "max_rss_mb": max([over["max_rss"], filt["max_rss"], *(t["max_rss"] for t in tiles)]),
            "rays": rays, "rays_per_px": rays / (w * h)}


def write_timings(folder: str, out: str) -> None:
    """One CSV row per benchmark TSV of a folder, by name: wall_s, cpu_s, max_rss_mb."""
    with open(out, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["benchmark", "wall_s", "cpu_s", "max_rss_mb"])
        for p in sorted(Path(folder).glob("*.tsv")):
            b = read_benchmark(str(p))
            w.writerow([p.stem, f"{b['s']:.6g}", f"{b['cpu_time']:.6g}", f"{b['max_rss']:.6g}"])
