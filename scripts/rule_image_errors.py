"""Rule script: image error and cost of stage / sweep pictures against the reference.

Cost of a picture = its lighting (the calibrated octree's photon map, when the plan has
one; `lighting_jobs`) + the overture + every tile of its render + its filter: CPU and wall
seconds from each job's CPU file (bash's `time` of its pipeline, exact), summed; max_rss
the largest of their `benchmark:` files. Rays are primary
rays (the overture's and the render's; ambient rays are not counted).
"""

import csv
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import hdrio, metrics  # noqa: E402
from radpano.costs import job_cost  # noqa: E402

FIELDS = ["name", "kind", "render", "factor", "jitter", "radius", "rel_rmse",
          "rel_rmse_edges", "pu_ssim_err", "cpu_s", "render_cpu_s", "filter_cpu_s", "wall_s",
          "max_rss_mb", "rays", "rays_per_px"]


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
