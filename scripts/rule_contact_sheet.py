"""Rule script: the study-area contact sheet (the paper's Figure 8) and stage previews.

Display mapping, the same fixed operator for every panel: v = clip(L / Lw, 0, 1)^(1/2.2)
with Lw = the reference's 95th-percentile luminance (a linear exposure, clipped, gamma 2.2;
grey from luminance on the contact sheet, as the paper's 8-bit grey crops; per channel
in the previews). Fixed, so that panels differ only where the pictures do — a
histogram tone mapper would choose a different curve for each.

Study areas: [x0, y0, x1, y1] as fractions of the over-under picture (left eye y < .5),
cropped to whole output pixels (floor / ceil), shown at `zoom` x nearest neighbour
(each output pixel a zoom × zoom block).
"""

import math
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import hdrio  # noqa: E402

GAMMA = 2.2


def read_cd(path: str, env: dict[str, str]) -> np.ndarray:
    """H×W×3 in cd/m² units per channel (EXPOSURE undone, × 179)."""
    info = hdrio.header_info(Path(path), env)
    return hdrio.read_with_pvalue(Path(path), env) * hdrio.EFFICACY / info["exposure"]


def white(ref_cd: np.ndarray) -> float:
    return float(np.percentile(ref_cd @ hdrio.LUM_WEIGHTS, 95))


def display(x: np.ndarray, lw: float) -> np.ndarray:
    return np.clip(x / lw, 0, 1) ** (1 / GAMMA)


def crop_box(area, w: int, h: int) -> tuple[int, int, int, int]:
    x0, y0, x1, y1 = area
    c0, r0 = math.floor(x0 * w), math.floor(y0 * h)
    c1, r1 = max(c0 + 1, math.ceil(x1 * w)), max(r0 + 1, math.ceil(y1 * h))
    return c0, r0, min(c1, w), min(r1, h)


def zoom(a: np.ndarray, k: int) -> np.ndarray:
    return np.repeat(np.repeat(a, k, axis=0), k, axis=1)


def contact_sheet(stages: dict[str, np.ndarray], areas: dict[str, list[float]], k: int,
                  lw: float, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.patches as patches
    import matplotlib.pyplot as plt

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
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.imsave(path, zoom(display(rgb_cd, lw), k))


def run(sm) -> None:
    env = dict(os.environ)
    ref = read_cd(sm.input.reference, env)
    lw = white(ref)
    if sm.rule == "stage_preview":
        preview(read_cd(sm.input.picture, env), lw, sm.output[0])
    else:
        pics = {s: read_cd(p, env) for s, p in zip(sm.params.stages, sm.input.stages)}
        pics["reference"] = ref
        contact_sheet(pics, dict(sm.params.areas), int(sm.params.zoom), lw, sm.output[0])
    Path(sm.log[0]).write_text(f"display white {lw:.4g} cd/m2\n")


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
