"""Comfortable poles: the eyes' separation faded toward zenith and nadir (config
view.pole_merge), as omni-directional stereo renderers do.

An over-under stereo panorama offsets each eye sideways along a circle round the neck; at
the poles that circle's direction is undefined, so whichever way the head turns, the two
eyes' pictures there disagree (swimming, doubled ceilings and floors). Fading the offset
to zero between two latitudes (Blender's stereo panoramas: 60° to 75°) makes both eyes
one picture near the poles. The fade is a smoothstep of |latitude|:

    fade = 1                      |lat| <= from_deg
    fade = 1 - t^2 (3 - 2 t)      t = (|lat| - from_deg) / (to_deg - from_deg)
    fade = 0                      |lat| >= to_deg

and the eye offset EY = ±IPD/2 x fade: the same operations as eqrays' -pole (and its
-compat -pole, the cal path's FADE), so the rays, the validation's point-to-pixel
projection and the footprints all agree. Contract: `pole_range` checks the config's
value and gives (from_deg, to_deg) or None (off); `fade` is the factor for an altitude.
"""
from __future__ import annotations

from typing import Any

Pole = tuple[float, float] | None
RCALC_PI = 3.14159265358979323846       # rcalc's PI, as eqrays uses it


def pole_range(view: dict[str, Any]) -> Pole:
    """(from_deg, to_deg) of config view.pole_merge, or None when it is null or false."""
    pm = view.get("pole_merge")
    if pm is None or pm is False:
        return None
    if not isinstance(pm, dict) or set(pm) != {"from_deg", "to_deg"}:
        raise ValueError(f"config view.pole_merge: {pm!r} must be null or "
                         "{from_deg: A0, to_deg: A1}")
    a0, a1 = float(pm["from_deg"]), float(pm["to_deg"])
    if not (0 <= a0 < a1 <= 90):
        raise ValueError(f"config view.pole_merge: from_deg {a0:g} and to_deg {a1:g} must "
                         "satisfy 0 <= from_deg < to_deg <= 90")
    return a0, a1


def fade(alt: float, pole: Pole) -> float:
    """The eye offset's factor at altitude alt (radians): 1 without a pole merge."""
    if pole is None:
        return 1.0
    a0, a1 = pole
    lat = abs(alt) * (180.0 / RCALC_PI)
    if lat <= a0:
        return 1.0
    if lat >= a1:
        return 0.0
    t = (lat - a0) / (a1 - a0)
    return 1.0 - t * t * (3.0 - 2.0 * t)


def eqrays_option(pole: Pole) -> str:
    """eqrays' option for a pole merge ('' without one)."""
    return f" -pole {pole[0]:.17g} {pole[1]:.17g}" if pole else ""


def cal_expressions(pole: Pole, altitude: str) -> str:
    """rcalc -e definitions that fade a stereo cal file's EY (its altitude variable named
    `altitude`): FADE as eqrays -compat -pole computes it, and EY redefined ('' without)."""
    if pole is None:
        return ""
    return (f";PA0:{pole[0]:.17g};PA1:{pole[1]:.17g};"
            f"PLAT=if({altitude},{altitude},-{altitude})*(180/PI);PT=(PLAT-PA0)/(PA1-PA0);"
            "FADE=if(PLAT-PA0,if(PLAT-PA1,0,1-PT*PT*(3-2*PT)),1);"
            "EY=if($1-YD/2,-0.5*IPD,0.5*IPD)*FADE")
