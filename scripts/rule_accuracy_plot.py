"""Rule script: accuracy.png — image error vs CPU seconds for the stages and the sweep,
one panel per error, the Pareto front (lower error for less CPU) marked, A–E labelled."""

import csv
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import metrics  # noqa: E402

PANELS = (("rel_rmse", "relative RMSE, whole picture"),
          ("rel_rmse_edges", "relative RMSE, edge pixels"),
          ("pu_ssim_err", "1 − SSIM of PU21 luminance"))


def load(path: str) -> list[dict]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("cpu_s", *(p for p, _ in PANELS)):
            r[k] = float(r[k])
    return rows


def plot(rows: list[dict], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    factors = sorted({int(r["factor"]) for r in rows})
    cmap = plt.get_cmap("viridis")
    colour = {f: cmap(i / max(1, len(factors) - 1)) for i, f in enumerate(factors)}
    fig, axes = plt.subplots(1, len(PANELS), figsize=(16, 5))
    for ax, (key, label) in zip(axes, PANELS):
        x = [max(r["cpu_s"], 1e-2) for r in rows]
        y = [r[key] for r in rows]
        front = metrics.pareto_front(x, y)
        pts = sorted((xi, yi) for xi, yi, f in zip(x, y, front) if f)
        ax.step([p[0] for p in pts], [p[1] for p in pts], where="post", ls="--", c="0.4",
                lw=1, label="Pareto front")
        for r, xi, yi, f in zip(rows, x, y, front):
            fac = int(r["factor"])
            if r["kind"] == "stage":
                ax.plot(xi, yi, "*", ms=16, c="tab:red", mec="k", zorder=5)
                ax.annotate(r["name"], (xi, yi), textcoords="offset points", xytext=(7, 5),
                            fontsize=12, weight="bold", color="tab:red", zorder=6)
            else:
                m = "o" if r["jitter"] == "True" else "s"
                ax.plot(xi, yi, m, ms=6, c=colour[fac], alpha=0.8)
            if f:
                ax.plot(xi, yi, "o", ms=13, mfc="none", mec="k", zorder=4)
        for fac in factors:
            ax.plot([], [], "o", c=colour[fac], label=f"sweep {fac}x jittered")
            ax.plot([], [], "s", c=colour[fac], label=f"sweep {fac}x pixel centres")
        ax.plot([], [], "*", c="tab:red", mec="k", ms=12, label="stages A-E")
        ax.plot([], [], "o", mfc="none", mec="k", ms=10, label="on the front")
        ax.set_xscale("log")
        ax.set_xlabel("CPU seconds (overture + render tiles + filter, user + system)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    fig.suptitle("Image error against the converged reference vs CPU time "
                 "(sweep point labels in accuracy.csv: x<factor>_<jit|pc>_r<radius>)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    plot(load(sm.input[0]), sm.output[0])
    Path(sm.log[0]).write_text("ok\n")
