"""Rule script: image error and cost of stage / sweep pictures against the reference.

Cost of a picture = its lighting (the calibrated octree's photon map, when the plan has
one; `lighting_jobs`) + the overture + every tile of its render + its filter: CPU and wall
seconds from each job's CPU file (bash's `time` of its pipeline, exact), summed; max_rss
the largest of their `benchmark:` files. Rays are primary
rays (the overture's and the render's; ambient rays are not counted).
"""

import csv
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hdrio  # noqa: E402
import metrics  # noqa: E402

FIELDS = ["name", "kind", "render", "factor", "jitter", "radius", "rel_rmse",
          "rel_rmse_edges", "pu_ssim_err", "cpu_s", "render_cpu_s", "filter_cpu_s", "wall_s",
          "max_rss_mb", "rays", "rays_per_px"]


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


def job_cost(results: str, job: str | None) -> dict[str, float]:
    """A job's cpu_time and s from its exact CPU file (results/cpu/<job>.txt), max_rss from
    its Snakemake benchmark (results/benchmarks/<job>.tsv); no job, no cost."""
    if job is None:
        return {"cpu_time": 0.0, "s": 0.0, "max_rss": 0.0}
    return {**read_cpu(f"{results}/cpu/{job}.txt"),
            "max_rss": read_benchmark(f"{results}/benchmarks/{job}.tsv")["max_rss"]}


def luminance(path: str, env: dict[str, str]):
    info = hdrio.header_info(Path(path), env)
    return hdrio.luminance(hdrio.read_with_pvalue(Path(path), env), info["exposure"])


def cost(entry: dict, p) -> dict[str, float]:
    over = job_cost(p["results"], "overture")
    for job in p.get("lighting_jobs", []):           # the photon map: shared, like the overture
        extra = job_cost(p["results"], job)
        over = {"cpu_time": over["cpu_time"] + extra["cpu_time"], "s": over["s"] + extra["s"],
                "max_rss": max(over["max_rss"], extra["max_rss"])}
    tiles = [job_cost(p["results"], job) for job in p["render_jobs"][entry["render"]]]
    filt = job_cost(p["results"], entry.get("filter_job"))
    render_cpu = over["cpu_time"] + sum(t["cpu_time"] for t in tiles)
    w, h = p["size"]
    rw, rh = p["render_sizes"][entry["render"]]
    rays = p["overture_rays"] + rw * rh
    return {"cpu_s": render_cpu + filt["cpu_time"], "render_cpu_s": render_cpu,
            "filter_cpu_s": filt["cpu_time"],
            "wall_s": over["s"] + sum(t["s"] for t in tiles) + filt["s"],
            "max_rss_mb": max([over["max_rss"], filt["max_rss"], *(t["max_rss"] for t in tiles)]),
            "rays": rays, "rays_per_px": rays / (w * h)}


def table(entries: list[dict], reference: str, p, env: dict[str, str]) -> list[dict]:
    ref = luminance(reference, env)
    edges = metrics.edge_mask(ref, p["edge_fraction"])
    rows = []
    for e in entries:
        lum = luminance(e["picture"], env)
        row = {k: e.get(k, "") for k in ("name", "kind", "render", "factor", "jitter", "radius")}
        row.update(metrics.image_errors(lum, ref, edges))
        row.update(cost(e, p))
        rows.append(row)
    return rows


def write_csv(path: str, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def run(sm) -> None:
    p = dict(sm.params.items())
    rows = table(sm.params.entries, sm.input.reference, p, dict(os.environ))
    write_csv(sm.output[0], rows)
    with open(sm.log[0], "w") as log:
        print(Path(sm.output[0]).read_text(), file=log)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
