"""The studies' figures: accuracy.png, lighting.png, the contact sheet (the paper's
Figure 8) and the stage previews, each written as a PNG (matplotlib, Agg).

Display mapping of the contact sheet and the previews, the same fixed operator for every
panel: v = clip(L / Lw, 0, 1)^(1/2.2) with Lw = the reference's 95th-percentile luminance
(`white`: a linear exposure, clipped, gamma 2.2; grey from luminance on the contact sheet,
as the paper's 8-bit grey crops; per channel in the previews). Fixed, so that panels
differ only where the pictures do — a histogram tone mapper would choose a different
curve for each.

Study areas: [x0, y0, x1, y1] as fractions of the over-under picture (left eye y < .5),
cropped to whole output pixels (floor / ceil), shown at `zoom` x nearest neighbour
(each output pixel a zoom × zoom block).

Pictures here are arrays in cd/m² (hdrio.read_cd); tables are lists of row dicts with
numbers as floats (accuracy.read_table, lighting.table_rows).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from radpano import hdrio, metrics

GAMMA = 2.2
ACCURACY_PANELS = (("rel_rmse", "relative RMSE, whole picture"),
                   ("rel_rmse_edges", "relative RMSE, edge pixels"),
                   ("pu_ssim_err", "1 − SSIM of PU21 luminance"),
                   ("flip", "HDR-FLIP at the headset panorama's ppd"))


def _pyplot():
    """matplotlib.pyplot on the Agg backend (no display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


# ---------------------------------------------------------------- the display mapping

def white(ref_cd: np.ndarray) -> float:
    """The display white Lw: the reference's 95th-percentile luminance, cd/m²."""
    return float(np.percentile(ref_cd @ hdrio.LUM_WEIGHTS, 95))


def display(x: np.ndarray, lw: float) -> np.ndarray:
    """v = clip(x / lw, 0, 1)^(1/GAMMA)."""
    return np.clip(x / lw, 0, 1) ** (1 / GAMMA)


def crop_box(area: Sequence[float], w: int, h: int) -> tuple[int, int, int, int]:
    """A study area's pixels (c0, r0, c1, r1), at least one, inside a w × h picture."""
    x0, y0, x1, y1 = area
    c0, r0 = math.floor(x0 * w), math.floor(y0 * h)
    c1, r1 = max(c0 + 1, math.ceil(x1 * w)), max(r0 + 1, math.ceil(y1 * h))
    return c0, r0, min(c1, w), min(r1, h)


def zoom(a: np.ndarray, k: int) -> np.ndarray:
    """Each pixel a k × k block (nearest neighbour)."""
    return np.repeat(np.repeat(a, k, axis=0), k, axis=1)


# ---------------------------------------------------------------- stage pictures

def contact_sheet(stages: Mapping[str, np.ndarray], areas: Mapping[str, Sequence[float]],
                  k: int, lw: float, path: str) -> None:
    """The first picture's left eye with the study areas marked, then one row per area of
    every picture's crop at k × nearest neighbour, in the order given."""
    plt = _pyplot()
    import matplotlib.patches as patches

    names = list(stages)
    h, w, _ = stages[names[0]].shape
    grey = {n: display(v @ hdrio.LUM_WEIGHTS, lw) for n, v in stages.items()}
    boxes = {a: crop_box(r, w, h) for a, r in areas.items()}
    cw = max(b[2] - b[0] for b in boxes.values()) * k
    ch = max(b[3] - b[1] for b in boxes.values()) * k
    dpi = 100
    fw = len(names) * (cw + 24) / dpi + 0.6          # inches: each crop ~ its own pixels
    row = (ch + 30) / dpi
    top = fw / 2 * 0.9                                # the left eye overview, 2:1
    fig = plt.figure(figsize=(fw, top + len(areas) * row + 0.6), dpi=dpi)
    gs = fig.add_gridspec(len(areas) + 1, len(names), height_ratios=[top] + [row] * len(areas))
    ax = fig.add_subplot(gs[0, :])
    first = names[0]
    ax.imshow(grey[first][: h // 2], cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    for a, (c0, r0, c1, r1) in boxes.items():
        ax.add_patch(patches.Rectangle((c0 - .5, r0 - .5), c1 - c0, r1 - r0, fill=False,
                                       ec="red", lw=1.5))
        ax.annotate(a, (c1 + 0.5, r0 + 0.5), color="red", fontsize=10, weight="bold",
                    va="top")
    ax.set_title(f"{first}, left eye, with the study areas. Below: {k * 100} % nearest "
                 f"neighbour;\ndisplay v = clip(L / {lw:.0f} cd/m²)^(1/{GAMMA:g}) for "
                 "every panel", fontsize=9)
    ax.axis("off")
    for i, (a, (c0, r0, c1, r1)) in enumerate(boxes.items(), start=1):
        for j, n in enumerate(names):
            sub = fig.add_subplot(gs[i, j])
            sub.imshow(zoom(grey[n][r0:r1, c0:c1], k), cmap="gray", vmin=0, vmax=1,
                       interpolation="nearest")
            sub.set_xticks([])
            sub.set_yticks([])
            if i == 1:
                sub.set_title(n, fontsize=12, weight="bold")
            if j == 0:
                sub.set_ylabel(a, fontsize=12, weight="bold")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def preview(rgb_cd: np.ndarray, lw: float, path: str, k: int = 4) -> None:
    """A picture in colour, displayed per channel, at k × nearest neighbour."""
    plt = _pyplot()
    plt.imsave(path, zoom(display(rgb_cd, lw), k))


# ---------------------------------------------------------------- the studies' plots

def accuracy_plot(rows: list[dict[str, Any]], path: str) -> None:
    """accuracy.png: image error vs CPU seconds for the stages and the sweep, one panel
    per error, the Pareto front (lower error for less CPU) marked, A–F labelled, stage F's
    threshold sweep (render F_<variant>) apart from the factor sweep."""
    plt = _pyplot()
    factors = sorted({int(r["factor"]) for r in rows})
    cmap = plt.get_cmap("viridis")
    colour = {f: cmap(i / max(1, len(factors) - 1)) for i, f in enumerate(factors)}
    fig, axes = plt.subplots(1, len(ACCURACY_PANELS), figsize=(21, 5))
    for ax, (key, label) in zip(axes, ACCURACY_PANELS):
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
                # D, E and F lie together with the 3x sweep (E is D's render, F refines
                # little at a small size): each label on its own side, with a leader line
                off = {"D": (0, 28), "E": (-34, -26), "F": (26, -26)}.get(r["name"], (7, 5))
                ax.annotate(r["name"], (xi, yi), textcoords="offset points", xytext=off,
                            fontsize=12, weight="bold", color="tab:red", zorder=6,
                            ha="center" if r["name"] in "DEF" else "left",
                            arrowprops=dict(arrowstyle="-", color="tab:red", lw=0.8)
                            if r["name"] in "DEF" else None)
            elif str(r["render"]).startswith("F_"):
                ax.plot(xi, yi, "^", ms=8, c="tab:orange", mec="k", alpha=0.9)
            else:
                m = "o" if r["jitter"] == "True" else "s"
                ax.plot(xi, yi, m, ms=6, c=colour[fac], alpha=0.8)
            if f:
                ax.plot(xi, yi, "o", ms=13, mfc="none", mec="k", zorder=4)
        for fac in factors:
            ax.plot([], [], "o", c=colour[fac], label=f"sweep {fac}x jittered")
            ax.plot([], [], "s", c=colour[fac], label=f"sweep {fac}x pixel centres")
        ax.plot([], [], "^", c="tab:orange", mec="k", ms=8, label="stage F's thresholds")
        ax.plot([], [], "*", c="tab:red", mec="k", ms=12, label="stages A-F")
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


def _short(n: float) -> str:
    """A photon count as a label: 200000 -> 200k, 2000000 -> 2M."""
    for div, unit in ((1e6, "M"), (1e3, "k")):
        if n >= div:
            return f"{n / div:g}{unit}"
    return f"{n:g}"


LABEL_OFFSETS = ((6, 4), (6, -11), (-8, 9), (-8, -15), (6, 15), (6, -22), (-8, 20),
                 (-8, -26))       # points from the marker, the text left or right of it


def place_labels(ax: Any, labels: list[tuple[float, float, str, str]], fontsize: float,
                 size_px: float, avoid: Sequence[tuple[float, float]] = ()) -> None:
    """Annotate each (x, y, text, colour) at the first offset whose box (estimated from
    the text's length) meets no marker and no label placed before it: labels of points
    that lie together go round them instead of on each other."""
    fig = ax.figure
    fig.canvas.draw()                        # the axes' final scales and limits
    to_px = ax.transData.transform
    pt = fig.dpi / 72.0
    w_char, h = 0.6 * fontsize * pt, fontsize * pt
    marks = [to_px((x, y)) for x, y, _, _ in labels]
    boxes: list[tuple[float, float, float, float]] = [
        (mx - size_px, my - size_px, mx + size_px, my + size_px)
        for mx, my in [*marks, *(to_px(p) for p in avoid)]]
    for (x, y, txt, colour), (mx, my) in zip(labels, marks):
        w = w_char * len(txt)
        choice = LABEL_OFFSETS[0]
        for dx, dy in LABEL_OFFSETS:
            x0 = mx + dx * pt - (w if dx < 0 else 0)
            y0 = my + dy * pt
            box = (x0, y0, x0 + w, y0 + h)
            if not any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3]
                       for b in boxes):
                choice = (dx, dy)
                break
        dx, dy = choice
        x0 = mx + dx * pt - (w if dx < 0 else 0)
        boxes.append((x0, my + dy * pt, x0 + w, my + dy * pt + h))
        ax.annotate(txt, (x, y), textcoords="offset points", xytext=choice, fontsize=fontsize,
                    color=colour, ha="right" if dx < 0 else "left", va="bottom")


def lighting_plot(rows: list[dict[str, Any]], path: str) -> None:
    """lighting.png: each setting's error against the converged solution and against the
    measured points vs the CPU seconds of rtrace + mkpmap, one series per option. Each
    point is labelled with its setting's value (photon maps: photons/bandwidth; -ad and
    -aa, whose few points lie together: one label a series), placed round its marker
    where it covers no other marker or label (place_labels)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    colours = {"ab": "tab:blue", "ad": "tab:orange", "aa": "tab:green",
               "photons": "tab:purple", "paper": "tab:red"}
    names = {"photons": "photon map (photons/bandwidth)", "paper": "the paper's options"}
    conv = next(r for r in rows if r["option"] == "converged")
    deep = next(r for r in rows if r["option"] == "deep")
    deep_ab = deep["rtrace"].split("-ab ")[1].split()[0] if "-ab " in deep["rtrace"] else "?"
    # left: log error, every point labelled; right: the converged settings all sit at the
    # model's own error against the measurements, so only -ab and the paper's are labelled
    panels = ((axes[0], "grid_rel_rmse",
               "relative RMSE against the converged solution\n(grid of directions, "
               "solid-angle weighted)", True),
              (axes[1], "rmse_measured", "RMSE against the measured luminances (cd/m²)",
               False))
    for ax, key, ylabel, every in panels:
        labels: list[tuple[float, float, str, str]] = []
        points: list[tuple[float, float]] = []
        for opt, c in colours.items():
            rs = sorted((r for r in rows if r["option"] == opt), key=lambda r: r["cpu_total_s"])
            if not rs:
                continue
            x = [max(r["cpu_total_s"], 1e-2) for r in rs]
            style = "o" if opt in ("photons", "paper") else "o-"
            ax.plot(x, [r[key] for r in rs], style, color=c, label=names.get(opt, f"-{opt}"))
            points += [(xi, r[key]) for xi, r in zip(x, rs)]
            if not every and opt not in ("ab", "paper"):
                continue
            if opt in ("ad", "aa"):
                vals = ", ".join(v if isinstance(v, str) else f"{v:g}"
                                 for v in (q["value"] for q in rs))
                labels.append((x[0], rs[0][key], f"-{opt} {vals}", c))
                continue
            for r, xi in zip(rs, x):
                if opt == "photons":
                    txt = f"{_short(float(r['photons']))}/{float(r['bandwidth']):g}"
                elif opt == "paper":
                    txt = "paper"
                else:
                    txt = r["value"] if isinstance(r["value"], str) else f"{r['value']:g}"
                labels.append((xi, r[key], txt, c))
        ys = [r[key] for r in rows if r[key] > 0]
        floor = min(ys) / 2 if ys else 1e-3
        # the converged solution is 0 against itself: drawn on the log axis's floor
        ax.plot([max(conv["cpu_total_s"], 1e-2)], [conv[key] if conv[key] > 0 else floor],
                "k*", ms=12, label="the converged solution")
        ax.plot([max(deep["cpu_total_s"], 1e-2)], [deep[key]], "kD", ms=7,
                label=f"path tracing (-ab {deep_ab}, no ambient cache): the check")
        ax.set_xscale("log")
        if every:
            ax.set_yscale("log")       # the settings span two decades of error
        else:
            ax.annotate("photon maps, -ad, -aa, path tracing\nand the converged solution: "
                        "all at\nthe model's own error (values: left)",
                        (0.03, 0.3), xycoords="axes fraction", fontsize=8.5, color="0.3")
        ax.set_xlabel("CPU seconds of rtrace + mkpmap (getrusage)")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title("against the converged solution (its own star: 0, on the floor)" if every
                     else "against the measured luminances")
        labels.sort(key=lambda q: (q[0], q[1]))
        points += [(max(r["cpu_total_s"], 1e-2), r[key]) for r in (deep,)]
        place_labels(ax, labels, 8.5, 5.0, points)
    handles, names_ = axes[0].get_legend_handles_labels()
    fig.legend(handles, names_, loc="lower center", ncol=4, fontsize=9.5, frameon=False)
    fig.suptitle(f"Lighting accuracy per setting (converged: {conv['rtrace']})", fontsize=7)
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
