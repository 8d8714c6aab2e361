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


def write_table(csv_path: Path, json_path: Path, stage: str, measured: Mapping[str, float],
                simulated: Mapping[str, float], traced: Mapping[str, float] | None,
                max_rmse: float) -> dict[str, object]:
    """validation_<stage>.csv (point, measured, simulated, error[, traced]) and a JSON summary."""
    names = list(measured)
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


def check(summary: Mapping[str, object]) -> None:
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
            w.writerow([r["stage"], f"{r['rmse']:.2f}", f"{r.get('rmse_traced', float('nan')):.2f}",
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
