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


def calibrate(octree: str, points_csv: str | None, viewpoint, rtrace_opts: list[str], samples: int,
              enabled: bool, out_json: str, out_csv: str, reason: str | None = None,
              lighting: dict | None = None) -> dict[str, Any]:
    """The calibration, written to out_json (all of it: k, the lighting method, nominal,
    calibrated and measured luminances by point, the RMSE before the fit (k = 1) and
    after it) and out_csv (point, measured, nominal, calibrated, in the points' order);
    returned."""
    if points_csv is None or any(p.measured is None
                                 for p in pts.load_points(Path(points_csv))):
        return _uncalibrated(points_csv, out_json, out_csv, rtrace_opts, samples, reason,
                             lighting)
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


def _uncalibrated(points_csv: str | None, out_json: str, out_csv: str, rtrace_opts: list[str],
                  samples: int, reason: str | None, lighting: dict | None) -> dict[str, Any]:
    """No measured luminance to fit: k = 1, said so (the points are traced in stage V)."""
    why = (reason if points_csv is None and reason else
           "the scene has no reference points: nothing calibrated, k = 1" if points_csv is None
           else "the points have no measured_cd_m2: traced and reported, not fitted; k = 1")
    result = {"method": why, "enabled": False, "k": 1.0,
              "spot_half_angle_deg": SPOT_HALF_ANGLE_DEG, "samples_per_point": samples,
              "rtrace": " ".join(rtrace_opts), "lighting": lighting or {}, "nominal": {},
              "calibrated": {}, "measured": {}, "rmse_nominal": None, "rmse_fit": None}
    Path(out_json).write_text(json.dumps(result, indent=2) + "\n")
    with open(out_csv, "w", newline="") as f:
        csv.writer(f).writerow(["point", "measured", "nominal", "calibrated"])
    return result


def summary(result: dict[str, Any]) -> str:
    """One line for the log: k, the RMSE before and after, the interreflection method."""
    if result["rmse_nominal"] is None:
        return f"flux factor k = 1 ({result['method']})"
    return (f"flux factor k = {result['k']:.6g}; RMSE nominal {result['rmse_nominal']:.2f}, "
            f"fitted {result['rmse_fit']:.2f} cd/m2; interreflection: "
            f"{result['lighting'].get('method', '?')}")
