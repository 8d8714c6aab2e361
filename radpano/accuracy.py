"""The accuracy study's tables: the image error and the cost of stage and sweep pictures
against the converged reference (accuracy.csv, sweep/sweep.csv).

Each row: the picture's entry (name, kind, render, factor, jitter, radius; rules/
accuracy.smk and rules/common.smk SWEEP_ENTRIES), its errors (metrics.image_errors, the
edge mask from the reference; and HDR-FLIP, metrics.flip_error, at `flip_ppd` pixels per
degree: the headset-size panorama's, whatever size the study renders) and its cost
(costs.picture_cost). CSV numbers: floats with 6 significant digits ('%.6g'), the rest as
they are.
"""
from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from radpano import hdrio, metrics
from radpano.costs import picture_cost

FIELDS = ["name", "kind", "render", "factor", "jitter", "radius", "rel_rmse",
          "rel_rmse_edges", "pu_ssim_err", "flip", "cpu_s", "render_cpu_s", "filter_cpu_s",
          "wall_s", "max_rss_mb", "rays", "rays_per_px"]
ENTRY_FIELDS = ("name", "kind", "render", "factor", "jitter", "radius")
ERROR_FIELDS = ("rel_rmse", "rel_rmse_edges", "pu_ssim_err", "flip")


def error_table(entries: Iterable[Mapping[str, Any]], reference: str,
                p: Mapping[str, Any], env: dict[str, str]) -> list[dict[str, Any]]:
    """One row per entry (its `picture` read against `reference`); p: the pricing params
    (costs.picture_cost), edge_fraction and flip_ppd."""
    ref = hdrio.read_luminance(reference, env)
    ref_rgb = hdrio.read_cd(reference, env)
    edges = metrics.edge_mask(ref, p["edge_fraction"])
    rows = []
    for e in entries:
        lum = hdrio.read_luminance(e["picture"], env)
        row = {k: e.get(k, "") for k in ENTRY_FIELDS}
        row.update(metrics.image_errors(lum, ref, edges))
        row["flip"] = metrics.flip_error(hdrio.read_cd(e["picture"], env), ref_rgb,
                                         p["flip_ppd"])
        row.update(picture_cost(e, p))
        rows.append(row)
    return rows


def write_csv(path: str, fields: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """The rows under a header of `fields`, floats as '%.6g', '\\n' line ends."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(fields), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def read_table(path: str) -> list[dict[str, Any]]:
    """accuracy.csv back as rows, cpu_s and the errors as floats (the rest strings)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("cpu_s", *ERROR_FIELDS):
            r[k] = float(r[k])
    return rows
