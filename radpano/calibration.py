"""The luminaire's flux factor fitted to the measured reference points
(calibration.json and calibration.csv).

Each point is traced from the viewpoint (mean over a 1° meter spot: a 0.5° half angle)
in the scene lit by the nominal IES file, with the plan's options — its converged
interreflection method (the photon map of the nominal octree, or deep -ab) — then
k = Σ m·s / Σ s² (least squares, validation.fit_flux_factor; the picture is linear in
the flux). So k compares the luminaire's photometry with the measurements; it does not
absorb light a truncated bounce count left out. Calibration disabled: k = 1.
"""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any

from radpano import points as pts
from radpano import validation

SPOT_HALF_ANGLE_DEG = 0.5


def calibrate(octree: str, points_csv: str, viewpoint, rtrace_opts: list[str], samples: int,
              enabled: bool, out_json: str, out_csv: str, reason: str | None = None,
              lighting: dict | None = None) -> dict[str, Any]:
    """The calibration, written to out_json (all of it: k, the lighting method, nominal,
    calibrated and measured luminances by point, the RMSE before the fit (k = 1) and
    after it) and out_csv (point, measured, nominal, calibrated, in the points' order);
    returned."""
    plist = pts.load_points(Path(points_csv))
    nominal = pts.trace_luminance(Path(octree), viewpoint, plist, rtrace_opts, dict(os.environ),
                                  spot_deg=SPOT_HALF_ANGLE_DEG, samples=samples)
    names = [p.name for p in plist]
    measured = [p.measured for p in plist]
    sim = [nominal[n] for n in names]
    k = validation.fit_flux_factor(measured, sim) if enabled else 1.0
    result = {
        "method": reason or "least squares over the reference points: k = sum(m*s)/sum(s^2)",
        "enabled": enabled,
        "k": k,
        "spot_half_angle_deg": SPOT_HALF_ANGLE_DEG,
        "samples_per_point": samples,
        "rtrace": " ".join(rtrace_opts),
        "lighting": lighting or {},
        "nominal": dict(zip(names, sim)),
        "calibrated": {n: k * s for n, s in zip(names, sim)},
        "measured": dict(zip(names, measured)),
        "rmse_nominal": validation.rmse(measured, sim),
        "rmse_fit": validation.rmse(measured, [k * s for s in sim]),
    }
    Path(out_json).write_text(json.dumps(result, indent=2) + "\n")
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["point", "measured", "nominal", "calibrated"])
        for n, m, s in zip(names, measured, sim):
            w.writerow([n, f"{m:.2f}", f"{s:.3f}", f"{k * s:.2f}"])
    return result


def summary(result: dict[str, Any]) -> str:
    """One line for the log: k, the RMSE before and after, the interreflection method."""
    return (f"flux factor k = {result['k']:.6g}; RMSE nominal {result['rmse_nominal']:.2f}, "
            f"fitted {result['rmse_fit']:.2f} cd/m2; interreflection: "
            f"{result['lighting'].get('method', '?')}")
