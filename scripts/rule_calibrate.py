"""Rule script: fit one global luminaire flux factor to the measured reference points.

Traces each point from the viewpoint (mean over a 1° meter spot) in the scene lit by the
nominal IES file, with the plan's options — its converged interreflection method (the
photon map of the nominal octree, or deep -ab) — then k = Σ m·s / Σ s² (least squares;
the picture is linear in the flux). So k compares the luminaire's photometry with the
measurements; it no longer absorbs light a truncated bounce count left out. Writes
calibration.json (k, the lighting method, nominal and calibrated luminances, the RMSE
before the fit (k = 1) and after it) and a CSV.
"""

import csv
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import points as pts  # noqa: E402
from radpano import validation  # noqa: E402


def calibrate(octree: str, points_csv: str, viewpoint, rtrace_opts: list[str], samples: int,
              enabled: bool, out_json: str, out_csv: str, reason: str | None = None,
              lighting: dict | None = None) -> dict:
    plist = pts.load_points(Path(points_csv))
    nominal = pts.trace_luminance(Path(octree), viewpoint, plist, rtrace_opts, dict(os.environ),
                                  spot_deg=0.5, samples=samples)
    names = [p.name for p in plist]
    measured = [p.measured for p in plist]
    sim = [nominal[n] for n in names]
    k = validation.fit_flux_factor(measured, sim) if enabled else 1.0
    result = {
        "method": reason or "least squares over the reference points: k = sum(m*s)/sum(s^2)",
        "enabled": enabled,
        "k": k,
        "spot_half_angle_deg": 0.5,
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


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with open(sm.log[0], "w") as log:
        r = calibrate(sm.input.oct, sm.input.points, sm.params.viewpoint, sm.params.rtrace,
                      sm.params.samples, sm.params.enabled, sm.output.json, sm.output.csv,
                      sm.params.get("reason"),
                      json.loads(Path(sm.input.plan).read_text()).get("lighting"))
        print(f"flux factor k = {r['k']:.6g}; RMSE nominal {r['rmse_nominal']:.2f}, "
              f"fitted {r['rmse_fit']:.2f} cd/m2; interreflection: "
              f"{r['lighting'].get('method', '?')}", file=log)
