"""Colour of a light source from its correlated colour temperature, in Radiance RGB.

The chromaticity is the Planckian locus in CIE 1931 xy, from the cubic spline
approximation of Kim et al. (2002), "Design of advanced color temperature control
system for HDTV applications", J. Korean Phys. Soc. 41(6) 865-871 (valid 1667-25000 K;
within ~1e-3 of the locus computed from Planck's law and the CIE 1931 2-degree colour
matching functions). It is converted to RGB with Radiance's default primaries
(R .640 .330, G .290 .600, B .150 .060, white 1/3 1/3, equal-energy E), the same
RGB->XYZ matrix Radiance compiles (its Y row is 0.265105820 0.670105820 0.064788360),
and scaled to unit luminance, so that giving a luminaire a colour never changes its
photometry.

    python bin/cct.py 3961      prints "r g b"
"""
from __future__ import annotations

import numpy as np

# Radiance's default primaries and white (src/common/color.h: CIE_x_r ... CIE_y_w).
PRIMARIES = {"r": (0.640, 0.330), "g": (0.290, 0.600), "b": (0.150, 0.060), "w": (1 / 3, 1 / 3)}
# Luminance weights Radiance compiles for those primaries (docs/DESIGN.md §A).
LUMINANCE_WEIGHTS = (0.265105820, 0.670105820, 0.064788360)

KMIN, KMAX = 1667.0, 25000.0


def xy_to_xyz(x: float, y: float, Y: float = 1.0) -> np.ndarray:
    """XYZ of chromaticity (x, y) at luminance Y."""
    if y <= 0:
        raise ValueError(f"chromaticity y must be > 0, got {y}")
    return np.array([x / y * Y, Y, (1.0 - x - y) / y * Y])


def rgb_to_xyz_matrix(primaries: dict[str, tuple[float, float]] = PRIMARIES) -> np.ndarray:
    """3x3 matrix M with XYZ = M @ rgb: columns are the primaries' XYZ, scaled so rgb
    (1, 1, 1) is the white point at Y = 1."""
    cols = np.column_stack([xy_to_xyz(*primaries[c]) for c in "rgb"])
    scale = np.linalg.solve(cols, xy_to_xyz(*primaries["w"]))
    return cols * scale


M_RGB2XYZ = rgb_to_xyz_matrix()
M_XYZ2RGB = np.linalg.inv(M_RGB2XYZ)


def planckian_xy(kelvin: float) -> tuple[float, float]:
    """CIE 1931 xy of a blackbody at `kelvin` (Kim et al. 2002, 1667-25000 K)."""
    t = float(kelvin)
    if not KMIN <= t <= KMAX:
        raise ValueError(f"CCT must be within {KMIN:.0f}..{KMAX:.0f} K, got {kelvin}")
    if t <= 4000.0:
        x = -0.2661239e9 / t**3 - 0.2343589e6 / t**2 + 0.8776956e3 / t + 0.179910
    else:
        x = -3.0258469e9 / t**3 + 2.1070379e6 / t**2 + 0.2226347e3 / t + 0.240390
    if t <= 2222.0:
        y = -1.1063814 * x**3 - 1.34811020 * x**2 + 2.18555832 * x - 0.20219683
    elif t <= 4000.0:
        y = -0.9549476 * x**3 - 1.37418593 * x**2 + 2.09137015 * x - 0.16748867
    else:
        y = 3.0817580 * x**3 - 5.87338670 * x**2 + 3.75112997 * x - 0.37001483
    return x, y


def luminance(rgb) -> float:
    """Radiance luminance weight of an RGB triple (0.2651 r + 0.6701 g + 0.0648 b)."""
    return float(np.dot(LUMINANCE_WEIGHTS, rgb))


def xy_to_rgb(x: float, y: float) -> tuple[float, float, float]:
    """Radiance RGB of chromaticity (x, y), scaled to unit luminance."""
    rgb = M_XYZ2RGB @ xy_to_xyz(x, y)
    return tuple(float(c) for c in rgb / luminance(rgb))


def rgb_to_xy(rgb) -> tuple[float, float]:
    """Chromaticity of a Radiance RGB triple."""
    X, Y, Z = M_RGB2XYZ @ np.asarray(rgb, dtype=float)
    s = X + Y + Z
    return float(X / s), float(Y / s)


def cct_to_rgb(kelvin: float) -> tuple[float, float, float]:
    """Radiance RGB of a Planckian source at `kelvin`, unit luminance."""
    return xy_to_rgb(*planckian_xy(kelvin))
