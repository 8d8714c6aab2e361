"""Rule script: lighting accuracy per ambient setting against the converged solution.

Errors (each setting's luminances L against the converged solution's Lc):
- grid_rel_rmse: sqrt(mean_w (L − Lc)²) / mean_w Lc over the grid directions, weights
  cos(altitude) (solid angle);
- grid_bias: mean_w L / mean_w Lc − 1 (a missing bounce shows as a negative bias);
- points_rel_rmse: the same over the reference points (unweighted);
- rmse_measured: RMSE of the points against their measured luminance, cd/m² (the
  paper's statistic; the luminaire flux was calibrated with rtrace's own options).
CPU: the rule's benchmark (cpu_time, s, max_rss) and rtrace's own CPU (getrusage). The
plot uses rtrace's: Snakemake samples a job's CPU every 0.5 s for its first 15 s and
every 30 s after, so cpu_time misses the seconds after the last sample.
"""

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import points as pts  # noqa: E402
from rule_image_errors import read_benchmark  # noqa: E402

FIELDS = ["option", "value", "setting", "rtrace", "grid_rel_rmse", "grid_bias",
          "points_rel_rmse", "rmse_measured", "cpu_s", "wall_s", "max_rss_mb", "rtrace_cpu_s",
          "rays"]


def grid_weights(shape: list[int]) -> np.ndarray:
    n_az, n_alt = shape
    alt = np.radians(np.linspace(-60, 60, n_alt)) if n_alt > 1 else np.zeros(1)
    return np.repeat(np.cos(alt), n_az)


def errors(doc: dict, conv: dict, measured: dict[str, float]) -> dict[str, float]:
    w = grid_weights(doc["grid_shape"])
    g, gc = np.array(doc["grid"]), np.array(conv["grid"])
    names = sorted(measured)
    p = np.array([doc["points"][n] for n in names])
    pc = np.array([conv["points"][n] for n in names])
    m = np.array([measured[n] for n in names])
    return {"grid_rel_rmse": math.sqrt(float((w * (g - gc) ** 2).sum() / w.sum()))
            / float((w * gc).sum() / w.sum()),
            "grid_bias": float((w * g).sum() / (w * gc).sum()) - 1,
            "points_rel_rmse": math.sqrt(float(((p - pc) ** 2).mean())) / float(pc.mean()),
            "rmse_measured": math.sqrt(float(((p - m) ** 2).mean()))}


def rows_of(sm) -> list[dict]:
    docs = {s: json.loads(Path(f).read_text())
            for s, f in zip(sm.params.settings, sm.input.settings)}
    measured = {p.name: p.measured for p in pts.load_points(Path(sm.input.points))}
    rows = []
    for opt, val, setting in [("base", "", "base"), *sm.params.rows,
                              ("converged", "", "converged")]:
        b = read_benchmark(sm.params.benches[setting])
        d = docs[setting]
        rows.append({"option": opt, "value": val, "setting": setting,
                     "rtrace": " ".join(d["options"]),
                     **errors(d, docs["converged"], measured),
                     "cpu_s": b["cpu_time"], "wall_s": b["s"], "max_rss_mb": b["max_rss"],
                     "rtrace_cpu_s": d["rtrace_cpu_s"], "rays": d["rays"]})
    return rows


def plot(rows: list[dict], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    colours = {"ab": "tab:blue", "ad": "tab:orange", "aa": "tab:green"}
    for ax, key, label in ((axes[0], "grid_rel_rmse", "relative RMSE, grid of directions"),
                           (axes[1], "rmse_measured", "RMSE vs measured points, cd/m²")):
        for opt, c in colours.items():
            rs = sorted((r for r in rows if r["option"] == opt), key=lambda r: r["rtrace_cpu_s"])
            if not rs:
                continue
            x = [max(r["rtrace_cpu_s"], 1e-2) for r in rs]
            ax.plot(x, [r[key] for r in rs], "o-", color=c, label=f"-{opt}")
            for r, xi in zip(rs, x):
                ax.annotate(f"{r['value']:g}", (xi, r[key]), textcoords="offset points",
                            xytext=(4, 4), fontsize=8, color=c)
        conv = next(r for r in rows if r["option"] == "converged")
        ax.plot([max(conv["rtrace_cpu_s"], 1e-2)], [conv[key]], "k*", ms=12, label="converged")
        ax.set_xscale("log")
        ax.set_xlabel("CPU seconds of rtrace (getrusage)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("against the converged solution")
    axes[1].set_title("against the measured luminances")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Lighting accuracy per ambient setting (converged: {conv['rtrace']})",
                 fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(sm) -> None:
    rows = rows_of(sm)
    with open(sm.output.csv, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=FIELDS, lineterminator="\n")
        wr.writeheader()
        for r in rows:
            wr.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    plot(rows, sm.output.png)
    with open(sm.log[0], "w") as log:
        print(Path(sm.output.csv).read_text(), file=log)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
