"""Image error of a stage picture against the converged reference, and Pareto fronts.

Pictures are luminance arrays (cd/m²) of over-under equirect panoramas: `panels` stacked
eyes (2), each spanning latitude +90° (top row) to −90°, the 360° seam periodic.

- Every mean is solid-angle weighted: a row's weight is cos(latitude) of its centre, so
  the stretched rows near the poles count for the sphere they cover, not their pixels.
- rel_rmse = sqrt(mean_w (t − r)²) / mean_w r: the RMSE in units of the reference's mean
  luminance over the same pixels (an offset of c everywhere gives c / mean r exactly).
- Edge pixels: the top `fraction` (by count) of the reference's gradient magnitude of
  log10(L + 0.01 · mean L), central differences, periodic across the seam, never across
  the eye split. Log luminance so that an edge is a contrast: a 1 cd/m² step in a dark
  corner counts like a 100 cd/m² step at the luminaire, and the luminaire alone does not
  fill the mask.
- Perceptual: 1 − SSIM (Wang, Bovik, Sheikh, Simoncelli 2004: 11-tap Gaussian window,
  σ 1.5, K1 .01, K2 .03) on PU21-encoded luminance (Mantiuk & Azimi 2021, the
  'banding_glare' parameters). PU21 maps absolute cd/m² to perceptually uniform units
  (~256 at 100 cd/m², the 8-bit display range SSIM's constants assume), so SSIM, a
  structural (edge and texture) comparison made for display pictures, can judge an HDR
  picture in absolute units without a tone mapper choosing for it.
- HDR-FLIP (Andersson et al. 2021, NVIDIA's `flip-evaluator`): a colour difference judged
  over the range of exposures a viewer's eye might adapt to, at a given number of pixels per
  degree. Evaluated on each eye's picture apart (never across the eye split), its error map
  then averaged with the solid-angle weights. FLIP knows nothing of the 360° seam: the
  columns beside it are judged as a picture's border is.
"""
from __future__ import annotations

import math
from typing import Sequence

import flip_evaluator
import numpy as np

# PU21 'banding_glare' (pu21_encoder.m of the paper's code): p1..p7
PU21 = (0.353487901, 0.3734658629, 8.277049286e-05, 0.9062562627, 0.09150303166,
        0.9099517204, 596.3148142)
PU21_RANGE = (0.005, 10000.0)     # cd/m² the encoding is defined for (clamped outside)
SSIM_SIGMA = 1.5
SSIM_RADIUS = 5                   # 11 taps
SSIM_K = (0.01, 0.03)


def _panels(img: np.ndarray, panels: int) -> list[np.ndarray]:
    h = img.shape[0]
    if h % panels:
        raise ValueError(f"height {h} is not a multiple of {panels} panels")
    return np.split(img, panels, axis=0)


def solid_angle_weights(height: int, width: int, panels: int = 2) -> np.ndarray:
    """height × width weights ∝ cos(latitude of the row centre), each panel −90…+90°."""
    ph = height // panels
    lat = (0.5 - (np.arange(ph) + 0.5) / ph) * math.pi
    col = np.cos(lat)
    return np.tile(np.repeat(col[:, None], width, axis=1), (panels, 1))


def _wmean(x: np.ndarray, w: np.ndarray) -> float:
    return float((x * w).sum() / w.sum())


def _masked_weights(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None,
                    panels: int) -> np.ndarray:
    """Solid-angle weights of two same-shape pictures, times the mask (if any)."""
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: {a.shape} vs {b.shape}")
    w = solid_angle_weights(*b.shape, panels=panels)
    if mask is not None:
        w = w * mask
    if w.sum() <= 0:
        raise ValueError("empty mask")
    return w


def rel_rmse(test: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None,
             panels: int = 2) -> float:
    """sqrt(mean_w (test − ref)²) / mean_w ref over the mask (all pixels without one)."""
    w = _masked_weights(test, ref, mask, panels)
    mean = _wmean(ref, w)
    if mean <= 0:
        raise ValueError("reference mean is not positive")
    return math.sqrt(_wmean((test - ref) ** 2, w)) / mean


def log_gradient(lum: np.ndarray, panels: int = 2) -> np.ndarray:
    """|∇ log10(L + 0.01 mean L)| per pixel (per output pixel, central differences)."""
    g = np.log10(lum + 0.01 * max(float(lum.mean()), 1e-30))
    out = []
    for p in _panels(g, panels):
        gx = (np.roll(p, -1, axis=1) - np.roll(p, 1, axis=1)) / 2      # the seam wraps
        gy = np.gradient(p, axis=0) if p.shape[0] > 1 else np.zeros_like(p)
        out.append(np.hypot(gx, gy))
    return np.vstack(out)


def edge_mask(ref: np.ndarray, fraction: float = 0.1, panels: int = 2) -> np.ndarray:
    """The `fraction` of pixels with the largest log-luminance gradient of the reference."""
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    g = log_gradient(ref, panels)
    n = max(1, round(fraction * g.size))
    order = np.argsort(g, axis=None, kind="stable")[::-1][:n]
    mask = np.zeros(g.size, dtype=bool)
    mask[order] = True
    return mask.reshape(g.shape)


def flat_mask(ref: np.ndarray, fraction: float = 0.5, panels: int = 2) -> np.ndarray:
    """The `fraction` of pixels with the smallest log-luminance gradient of the reference
    (flat wall, ceiling, floor: where photon-map blotches show)."""
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    g = log_gradient(ref, panels)
    n = max(1, round(fraction * g.size))
    order = np.argsort(g, axis=None, kind="stable")[:n]
    mask = np.zeros(g.size, dtype=bool)
    mask[order] = True
    return mask.reshape(g.shape)


def independent_noise(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None,
                      panels: int = 2) -> float:
    """The relative RMS noise of either of two pictures that differ only by independent
    noise of equal variance: sqrt(mean_w (a − b)² / 2) / mean_w (a + b)/2."""
    w = _masked_weights(a, b, mask, panels)
    mean = _wmean((a + b) / 2, w)
    if mean <= 0:
        raise ValueError("mean is not positive")
    return math.sqrt(_wmean((a - b) ** 2, w) / 2) / mean


def pu21(lum: np.ndarray) -> np.ndarray:
    """PU21 perceptually uniform values of absolute luminance (cd/m²)."""
    p1, p2, p3, p4, p5, p6, p7 = PU21
    y = np.clip(lum, *PU21_RANGE) ** p4
    return np.maximum(p7 * (((p1 + p2 * y) / (1 + p3 * y)) ** p5 - p6), 0.0)


def _blur(img: np.ndarray, panels: int) -> np.ndarray:
    """Separable normalised Gaussian (σ 1.5, 11 taps): periodic across the seam,
    mirrored at each panel's top and bottom."""
    t = np.arange(-SSIM_RADIUS, SSIM_RADIUS + 1)
    k = np.exp(-t**2 / (2 * SSIM_SIGMA**2))
    k /= k.sum()
    out = []
    for p in _panels(img, panels):
        r = SSIM_RADIUS
        x = np.pad(p, ((0, 0), (r, r)), mode="wrap")
        x = sum(k[i] * x[:, i:i + p.shape[1]] for i in range(len(k)))
        y = np.pad(x, ((r, r), (0, 0)), mode="symmetric") if p.shape[0] > r else \
            np.pad(x, ((r, r), (0, 0)), mode="edge")
        out.append(sum(k[i] * y[i:i + p.shape[0]] for i in range(len(k))))
    return np.vstack(out)


def ssim(a: np.ndarray, b: np.ndarray, data_range: float, panels: int = 2) -> float:
    """Mean (solid-angle weighted) SSIM of two pictures in the same units."""
    c1 = (SSIM_K[0] * data_range) ** 2
    c2 = (SSIM_K[1] * data_range) ** 2
    ma, mb = _blur(a, panels), _blur(b, panels)
    va = _blur(a * a, panels) - ma**2
    vb = _blur(b * b, panels) - mb**2
    cov = _blur(a * b, panels) - ma * mb
    s = ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma**2 + mb**2 + c1) * (va + vb + c2))
    return _wmean(s, solid_angle_weights(*a.shape, panels=panels))


def pu_ssim_error(test: np.ndarray, ref: np.ndarray, panels: int = 2) -> float:
    """1 − SSIM of the PU21-encoded pictures (0 = identical)."""
    return 1.0 - ssim(pu21(test), pu21(ref), data_range=256.0, panels=panels)


def image_errors(test: np.ndarray, ref: np.ndarray, edges: np.ndarray,
                 panels: int = 2) -> dict[str, float]:
    """The three errors of one picture: rel_rmse, rel_rmse_edges, pu_ssim_err."""
    return {"rel_rmse": rel_rmse(test, ref, panels=panels),
            "rel_rmse_edges": rel_rmse(test, ref, edges, panels=panels),
            "pu_ssim_err": pu_ssim_error(test, ref, panels=panels)}


def flip_map(test_rgb: np.ndarray, ref_rgb: np.ndarray, ppd: float,
             panels: int = 2) -> np.ndarray:
    """H×W HDR-FLIP error (0 = identical, 1 = the largest) of two H×W×3 linear RGB
    pictures in the same units, each panel (eye) evaluated apart at `ppd` pixels per
    degree."""
    if test_rgb.shape != ref_rgb.shape or test_rgb.ndim != 3 or test_rgb.shape[2] != 3:
        raise ValueError(f"pictures must be the same H×W×3 shape, got {test_rgb.shape} and "
                         f"{ref_rgb.shape}")
    if not ppd > 0:
        raise ValueError(f"pixels per degree must be positive, got {ppd}")
    maps = []
    for t, r in zip(_panels(test_rgb, panels), _panels(ref_rgb, panels)):
        fmap, _, _ = flip_evaluator.evaluate(
            np.ascontiguousarray(np.maximum(r, 0), dtype=np.float32),
            np.ascontiguousarray(np.maximum(t, 0), dtype=np.float32),
            "HDR", applyMagma=False, computeMeanError=False, parameters={"ppd": float(ppd)})
        maps.append(np.asarray(fmap, dtype=np.float64).reshape(r.shape[:2]))
    return np.vstack(maps)


def flip_error(test_rgb: np.ndarray, ref_rgb: np.ndarray, ppd: float,
               panels: int = 2) -> float:
    """Mean HDR-FLIP error of flip_map, weighted by solid angle."""
    fmap = flip_map(test_rgb, ref_rgb, ppd, panels)
    return _wmean(fmap, solid_angle_weights(*fmap.shape, panels=panels))


def pareto_front(cost: Sequence[float], error: Sequence[float]) -> list[bool]:
    """True for each point no other point beats: none costs ≤ and errs ≤ with one <."""
    c = np.asarray(cost, dtype=float)
    e = np.asarray(error, dtype=float)
    front = []
    for i in range(len(c)):
        dominated = np.any((c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i])))
        front.append(not bool(dominated))
    return front
