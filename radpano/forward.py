"""The forward direction: where the panorama's centre column looks (config view.forward,
else the scene's own, else +X), as a vector, as an azimuth, and the study areas moved
with it. Nothing here prints or exits; a bad value raises ForwardError."""
from __future__ import annotations

import math
from typing import Any


class ForwardError(ValueError):
    """A forward direction that is neither an azimuth nor a horizontal-facing vector."""


def parse_forward(value: Any, where: str) -> list[float] | None:
    """A forward direction as [x, y, z] (an azimuth in degrees from +X, counter-clockwise
    seen from above, or a vector); None when not given."""
    if value is None:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise ForwardError(f"{where}: forward azimuth {value} is not finite")
        a = math.radians(float(value))
        return [math.cos(a), math.sin(a), 0.0]
    if (isinstance(value, list) and len(value) == 3
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
            and all(math.isfinite(x) for x in value)):
        if math.hypot(value[0], value[1]) < 1e-9:
            raise ForwardError(f"{where}: forward {value} has no horizontal part (a panorama "
                             "faces a direction round the vertical Z axis)")
        return [float(x) for x in value]
    raise ForwardError(f"{where}: forward must be an azimuth in degrees or [x, y, z], got "
                     f"{value!r}")


def forward_azimuth(forward: list[float] | None) -> float:
    """The azimuth (degrees from +X, counter-clockwise) of a forward direction; 0 = +X."""
    if forward is None:
        return 0.0
    return math.degrees(math.atan2(forward[1], forward[0]))


def follow_forward(areas: dict[str, list[float]],
                   azimuth_deg: float) -> dict[str, list[float]]:
    """Study areas given for a panorama facing +X, moved to stay on the same things in one
    whose centre column faces azimuth_deg: x shifts by azimuth/360 of the width (a thing at
    a fixed azimuth moves right as the forward direction turns counter-clockwise), wrapped
    round the seam; an area the seam would cut is kept whole against the right edge."""
    out: dict[str, list[float]] = {}
    for name, (x0, y0, x1, y1) in areas.items():
        w = x1 - x0
        nx0 = (x0 + azimuth_deg / 360.0) % 1.0 if azimuth_deg else x0
        if nx0 + w > 1.0:
            nx0 = 1.0 - w
        out[name] = [nx0, y0, nx0 + w, y1]
    return out
