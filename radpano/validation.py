"""Stage V: luminance at the reference points against the measured values, as RMSE.

Contract: `write_table` writes one stage's table and summary, `check` fails a stage whose
RMSE is above its threshold; `summarise` writes validation.csv across the stages and
lists the points whose stages disagree, `check_one_solution` fails on those. Failures
raise ValidationFailed naming the stage or point and its values.
"""
from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

# The paper's Section 3.2: measured (Hagner S1) and simulated (Radiance) cd/m².
PAPER_MEASURED = {"A": 112.0, "B": 108.0, "C": 120.0, "D": 161.0, "E": 80.0}
PAPER_SIMULATED = {"A": 87.2, "B": 85.8, "C": 128.0, "D": 157.0, "E": 74.0}


class ValidationFailed(RuntimeError):
    """The RMSE is above the configured threshold."""


def rmse(measured: Sequence[float], simulated: Sequence[float]) -> float:
    """Root mean square error, in the units of the inputs."""
    if len(measured) != len(simulated) or not measured:
        raise ValueError(f"rmse: need two equal, non-empty lists, got {len(measured)} and "
                         f"{len(simulated)}")
    return math.sqrt(sum((s - m) ** 2 for m, s in zip(measured, simulated)) / len(measured))


def fit_flux_factor(measured: Sequence[float], simulated: Sequence[float]) -> float:
    """The k minimising Σ(m − k·s)²: k = Σ m·s / Σ s² (the picture is linear in the flux)."""
    den = sum(s * s for s in simulated)
    if not den > 0:
        raise ValueError("fit_flux_factor: every simulated luminance is zero: the luminaire "
                         "does not light any reference point")
    return sum(m * s for m, s in zip(measured, simulated)) / den


def relative_rms(reference: Sequence[float], simulated: Sequence[float]) -> float:
    """sqrt(mean((s / r - 1)^2)): the relative difference of simulated from reference."""
    if len(reference) != len(simulated) or not reference:
        raise ValueError(f"relative_rms: need two equal, non-empty lists, got {len(reference)} "
                         f"and {len(simulated)}")
    if any(not r > 0 for r in reference):
        raise ValueError("relative_rms: a reference luminance is not positive")
    return math.sqrt(sum((s / r - 1) ** 2 for r, s in zip(reference, simulated)) / len(reference))


def write_table(csv_path: Path, json_path: Path, stage: str,
                measured: Mapping[str, float | None], simulated: Mapping[str, float],
                traced: Mapping[str, float] | None, max_rmse: float,
                max_relative: float | None = None) -> dict[str, object]:
    """validation_<stage>.csv (point, measured, simulated, error[, traced]) and a JSON summary.

    Points without a measured luminance (None) are checked against their direct traces
    instead: the summary's relative_rms (stage vs traced) must be at most max_relative;
    their csv has point, simulated, traced, difference."""
    names = list(measured)
    if any(measured[n] is None for n in names):
        return _write_traced(csv_path, json_path, stage, measured, simulated, traced or {},
                             max_rmse, max_relative)
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["point", "measured", "simulated", "error"] + (["traced"] if traced else []))
        for n in names:
            row = [n, f"{measured[n]:.2f}", f"{simulated[n]:.2f}",
                   f"{simulated[n] - measured[n]:.2f}"]
            w.writerow(row + ([f"{traced[n]:.2f}"] if traced else []))
    m = [measured[n] for n in names]
    summary: dict[str, object] = {
        "stage": stage,
        "rmse": rmse(m, [simulated[n] for n in names]),
        "max_rmse": max_rmse,
        "points": {n: {"measured": measured[n], "simulated": simulated[n]} for n in names},
    }
    if traced:
        summary["rmse_traced"] = rmse(m, [traced[n] for n in names])
    summary["passed"] = summary["rmse"] <= max_rmse
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _write_traced(csv_path: Path, json_path: Path, stage: str,
                  measured: Mapping[str, float | None], simulated: Mapping[str, float],
                  traced: Mapping[str, float], max_rmse: float,
                  max_relative: float | None) -> dict[str, object]:
    """write_table for points some or all of which have no measured luminance."""
    names = list(measured)
    missing = [n for n in names if n not in traced]
    if missing:
        raise ValueError(f"validation of stage {stage}: no direct trace of point(s) "
                         f"{', '.join(missing)}")
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["point", "measured", "simulated", "traced", "difference"])
        for n in names:
            m = measured[n]
            w.writerow([n, "" if m is None else f"{m:.2f}", f"{simulated[n]:.2f}",
                        f"{traced[n]:.2f}", f"{simulated[n] - traced[n]:.2f}"])
    rel = relative_rms([traced[n] for n in names], [simulated[n] for n in names])
    have = [n for n in names if measured[n] is not None]
    limit = 0.25 if max_relative is None else max_relative
    summary: dict[str, object] = {
        "stage": stage,
        "rmse": rmse([measured[n] for n in have], [simulated[n] for n in have]) if have else None,
        "max_rmse": max_rmse,
        "rmse_traced": rmse([traced[n] for n in names], [simulated[n] for n in names]),
        "relative_rms": rel,
        "max_relative": limit,
        "reference": "direct traces (nothing measured: not calibrated, k = 1)" if not have
                     else "measured where given, direct traces for the rest",
        "points": {n: {"measured": measured[n], "simulated": simulated[n], "traced": traced[n]}
                   for n in names},
    }
    summary["passed"] = rel <= limit and (summary["rmse"] is None or summary["rmse"] <= max_rmse)
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def check(summary: Mapping[str, object]) -> None:
    if not summary["passed"] and "relative_rms" in summary:
        raise ValidationFailed(
            f"validation of stage {summary['stage']}: relative RMS {summary['relative_rms']:.1%} "
            f"against direct traces exceeds validation.max_relative {summary['max_relative']:g}"
            + (f" or RMSE {summary['rmse']:.2f} exceeds validation.max_rmse "
               f"{summary['max_rmse']}" if summary["rmse"] is not None else "")
            + " (points: " + ", ".join(f"{n} {v['simulated']:.3g} vs {v['traced']:.3g}"
                                       for n, v in summary["points"].items()) + ")")
    if not summary["passed"]:
        raise ValidationFailed(
            f"validation of stage {summary['stage']}: RMSE {summary['rmse']:.2f} cd/m² exceeds "
            f"validation.max_rmse = {summary['max_rmse']} cd/m² (points: "
            + ", ".join(f"{n} {v['simulated']:.1f} vs {v['measured']:.1f}"
                        for n, v in summary["points"].items()) + ")")


def summarise(paths: Sequence[str], out_csv: str, spread: float) -> list[str]:
    """validation.csv (stage, rmse, rmse_traced, each point's simulated luminance) from the
    stages' summaries (`write_table`'s JSON); returns the problems: the points whose
    stages spread by more than `spread` of their mean."""
    runs = [json.loads(Path(p).read_text()) for p in paths]
    names = list(runs[0]["points"])
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stage", "rmse", "rmse_traced", *names])
        for r in runs:
            rm = "" if r["rmse"] is None else f"{r['rmse']:.2f}"
            w.writerow([r["stage"], rm, f"{r.get('rmse_traced', float('nan')):.2f}",
                        *(f"{r['points'][n]['simulated']:.2f}" for n in names)])
    problems = []
    for n in names:
        vals = [r["points"][n]["simulated"] for r in runs]
        mean = sum(vals) / len(vals)
        rel = (max(vals) - min(vals)) / mean if mean > 0 else float("inf")
        if rel > spread:
            problems.append(f"point {n}: stages give {', '.join(f'{v:.1f}' for v in vals)} "
                            f"cd/m² (spread {rel:.1%} > validation.stage_spread {spread:.0%})")
    return problems


def check_one_solution(problems: Sequence[str]) -> None:
    """ValidationFailed when `summarise` found points whose stages disagree."""
    if problems:
        raise ValidationFailed(
            "stages A-E do not share one lighting solution: " + "; ".join(problems))
