"""Rule script: lighting accuracy per setting against the converged solution.

Errors (each setting's luminances L against the converged solution's Lc):
- grid_rel_rmse: sqrt(mean_w (L − Lc)²) / mean_w Lc over the grid directions, weights
  cos(altitude) (solid angle);
- grid_bias: mean_w L / mean_w Lc − 1 (a missing bounce shows as a negative bias);
- points_rel_rmse: the same over the reference points (unweighted);
- points_max_rel: the largest |L / Lc − 1| over the reference points;
- rmse_measured: RMSE of the points against their measured luminance, cd/m² (the
  luminaire flux was calibrated with the plan's options).
The converged solution is verified first: "deep" (path tracing: deep -ab without the
ambient cache or a photon map) must agree with it within `agreement` (points_rel_rmse and
|grid_bias|), or the rule fails.
CPU: rtrace's own (getrusage) plus mkpmap's for the settings that build a photon map
(cpu_total_s, the plot's axis), and the rule's benchmark (cpu_time, s, max_rss), which
samples and misses part of a job.
"""

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import points as pts  # noqa: E402
from radpano.costs import read_benchmark  # noqa: E402

FIELDS = ["option", "value", "setting", "method", "photons", "bandwidth", "rtrace",
          "grid_rel_rmse", "grid_bias", "points_rel_rmse", "points_max_rel", "rmse_measured",
          "cpu_s", "wall_s", "max_rss_mb", "rtrace_cpu_s", "mkpmap_cpu_s", "cpu_total_s",
          "rays"]


class NotConverged(RuntimeError):
    """The two converged methods disagree."""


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
            "points_max_rel": float(np.abs(p / pc - 1).max()),
            "rmse_measured": math.sqrt(float(((p - m) ** 2).mean()))}


def rows_of(sm) -> list[dict]:
    docs = {s: json.loads(Path(f).read_text())
            for s, f in zip(sm.params.settings, sm.input.settings)}
    measured = {p.name: p.measured for p in pts.load_points(Path(sm.input.points))}
    rows = []
    for opt, val, setting in [("base", "", "base"), *sm.params.rows,
                              ("deep", "", "deep"), ("converged", "", "converged")]:
        b = read_benchmark(sm.params.benches[setting])
        d = docs[setting]
        mk = float(d.get("mkpmap_cpu_s", 0.0))
        rows.append({"option": opt, "value": val, "setting": setting,
                     "method": d.get("method", ""), "photons": d.get("photons", 0),
                     "bandwidth": d.get("bandwidth", 0), "rtrace": " ".join(d["options"]),
                     **errors(d, docs["converged"], measured),
                     "cpu_s": b["cpu_time"], "wall_s": b["s"], "max_rss_mb": b["max_rss"],
                     "rtrace_cpu_s": d["rtrace_cpu_s"], "mkpmap_cpu_s": mk,
                     "cpu_total_s": d["rtrace_cpu_s"] + mk, "rays": d["rays"]})
    return rows


def check_converged(rows: list[dict], agreement: float) -> str:
    """One line on the two methods' agreement; NotConverged when they differ too much."""
    deep = next(r for r in rows if r["setting"] == "deep")
    conv = next(r for r in rows if r["setting"] == "converged")
    worst = max(deep["points_rel_rmse"], abs(deep["grid_bias"]))
    line = (f"converged ({conv['method']}) vs path tracing: points' relative RMS "
            f"{100 * deep['points_rel_rmse']:.2f} % (largest {100 * deep['points_max_rel']:.2f} %), "
            f"grid bias {100 * deep['grid_bias']:+.2f} %, grid relative RMSE "
            f"{100 * deep['grid_rel_rmse']:.2f} % (agreement required: {100 * agreement:g} %)")
    if worst > agreement:
        raise NotConverged(line + ": the reference is not converged; raise "
                           "accuracy.converged's photons or ab")
    return line


def plot(rows: list[dict], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    colours = {"ab": "tab:blue", "ad": "tab:orange", "aa": "tab:green",
               "photons": "tab:purple", "paper": "tab:red"}
    for ax, key, label in ((axes[0], "grid_rel_rmse", "relative RMSE, grid of directions"),
                           (axes[1], "rmse_measured", "RMSE vs measured points, cd/m²")):
        for opt, c in colours.items():
            rs = sorted((r for r in rows if r["option"] == opt), key=lambda r: r["cpu_total_s"])
            if not rs:
                continue
            x = [max(r["cpu_total_s"], 1e-2) for r in rs]
            style = "o" if opt in ("photons", "paper") else "o-"
            label = {"photons": "photon map (photons/bandwidth)",
                     "paper": "the paper's options"}.get(opt, f"-{opt}")
            ax.plot(x, [r[key] for r in rs], style, color=c, label=label)
            for r, xi in zip(rs, x):
                txt = r["value"] if isinstance(r["value"], str) else f"{r['value']:g}"
                ax.annotate(txt, (xi, r[key]), textcoords="offset points",
                            xytext=(4, 4), fontsize=7, color=c)
        conv = next(r for r in rows if r["option"] == "converged")
        deep = next(r for r in rows if r["option"] == "deep")
        ax.plot([max(conv["cpu_total_s"], 1e-2)], [conv[key]], "k*", ms=12, label="converged")
        ax.plot([max(deep["cpu_total_s"], 1e-2)], [deep[key]], "kD", ms=7,
                label="deep -ab (the check)")
        ax.set_xscale("log")
        ax.set_xlabel("CPU seconds of rtrace + mkpmap (getrusage)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("against the converged solution")
    axes[1].set_title("against the measured luminances")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Lighting accuracy per setting (converged: {conv['rtrace']})", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(sm) -> None:
    rows = rows_of(sm)
    try:
        verdict = check_converged(rows, float(sm.params.agreement))
    except NotConverged as exc:
        with open(sm.log[0], "w") as log:
            print(str(exc), file=log)
        raise
    with open(sm.output.csv, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=FIELDS, lineterminator="\n")
        wr.writeheader()
        for r in rows:
            wr.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    plot(rows, sm.output.png)
    with open(sm.log[0], "w") as log:
        print(verdict, file=log)
        print(Path(sm.output.csv).read_text(), file=log)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
