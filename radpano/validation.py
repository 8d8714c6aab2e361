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
                traced: Mapping[str, float], footprints: Mapping[str, Mapping[str, float]],
                max_rmse: float, floor: float, sigmas: float,
                picture: str = "") -> dict[str, object]:
    """validation_<stage>.csv and its JSON summary: the two checks of stage V.

    The model: the luminances traced at the points (`traced`) against the measured ones,
    RMSE at most max_rmse (points without a measurement are not in it; none measured:
    nothing to check). The picture: each point's pixel (`simulated`) against the
    luminance traced over that stage's footprint round the same pixel (`footprints`:
    radpano.footprint.summarise), within footprint.limit(floor, sigmas) or, for a one-ray
    pixel, the footprint's own range. The picture's RMSE against the measurements is
    reported (the paper's figure of merit), not judged: next to an edge a pixel reads
    what its footprint covers."""
    from radpano import footprint as fpm

    names = list(measured)
    missing = [n for n in names if n not in traced or n not in footprints]
    if missing:
        raise ValueError(f"validation of stage {stage}: no direct trace or footprint of "
                         f"point(s) {', '.join(missing)}")
    have = [n for n in names if measured[n] is not None]
    rows, points = [], {}
    for n in names:
        fp = footprints[n]
        lim = fpm.limit(fp, floor, sigmas)
        ok = fpm.within(simulated[n], fp, floor, sigmas)
        points[n] = {"measured": measured[n], "traced": traced[n], "simulated": simulated[n],
                     "footprint": fp["mean"], "footprint_std": fp["std"],
                     "footprint_min": fp["min"], "footprint_max": fp["max"],
                     "n_eff": fp["n_eff"], "limit": lim, "agrees": ok}
        m = measured[n]
        rows.append([n, "" if m is None else f"{m:.2f}", f"{traced[n]:.2f}",
                     f"{fp['mean']:.2f}", f"{fp['std']:.2f}", f"{simulated[n]:.2f}",
                     f"{simulated[n] - fp['mean']:.2f}", f"{lim:.2f}", "yes" if ok else "NO"])
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["point", "measured", "traced", "footprint", "footprint_std", "simulated",
                    "difference", "limit", "agrees"])
        w.writerows(rows)
    model = rmse([measured[n] for n in have], [traced[n] for n in have]) if have else None
    positive = [n for n in names if footprints[n]["mean"] > 0]
    summary: dict[str, object] = {
        "stage": stage,
        "picture": picture,
        "rmse": rmse([measured[n] for n in have], [simulated[n] for n in have]) if have
        else None,
        "rmse_traced": model,
        "max_rmse": max_rmse,
        "model_passed": model is None or model <= max_rmse,
        "relative_rms": relative_rms([footprints[n]["mean"] for n in positive],
                                     [simulated[n] for n in positive]) if positive else None,
        "footprint_floor": floor,
        "footprint_sigmas": sigmas,
        "disagree": [n for n in names if not points[n]["agrees"]],
        "reference": ("direct traces over each pixel's footprint (nothing measured: not "
                      "calibrated, k = 1)" if not have else
                      "measured luminances for the model; direct traces over each pixel's "
                      "footprint for the picture"),
        "points": points,
    }
    summary["passed"] = bool(summary["model_passed"]) and not summary["disagree"]
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def check(summary: Mapping[str, object]) -> None:
    """ValidationFailed naming what failed: the model's RMSE, or each point whose pixel
    disagrees with its footprint (its values, and the settings that decide)."""
    stage = summary["stage"]
    pts = summary["points"]
    problems = []
    if not summary["model_passed"]:
        problems.append(
            f"the model's luminances traced at the points: RMSE {summary['rmse_traced']:.2f} "
            f"cd/m² exceeds validation.max_rmse = {summary['max_rmse']} cd/m² (points: "
            + ", ".join(f"{n} {v['traced']:.1f} vs {v['measured']:.1f}" for n, v in pts.items()
                        if v["measured"] is not None) + ")")
    for n in summary["disagree"]:
        v = pts[n]
        problems.append(
            f"point {n}: the pixel reads {v['simulated']:.3g} cd/m² where the luminance "
            f"traced over stage {stage}'s footprint is {v['footprint']:.3g} ± "
            f"{v['footprint_std']:.2g} cd/m² (range {v['footprint_min']:.3g}–"
            f"{v['footprint_max']:.3g}, {v['n_eff']:.3g} samples a pixel; allowed ± "
            f"{v['limit']:.3g}): the picture is not what the model shows there "
            f"(validation.footprint_floor {summary['footprint_floor']:g} and "
            f"footprint_sigmas {summary['footprint_sigmas']:g} decide)")
    if problems:
        raise ValidationFailed(f"validation of stage {stage}: " + "; ".join(problems))


def summarise(paths: Sequence[str], out_csv: str, spread: float,
              flatness: float = 0.1) -> tuple[list[str], list[str]]:
    """validation.csv (stage, rmse, rmse_traced, each point's simulated luminance) from the
    stages' summaries (`write_table`'s JSON). Returns (problems, notes): a problem is a
    point whose stages, each referred to its own footprint (pixel / footprint mean),
    spread by more than `spread` — checked where every stage's footprint is flat (its
    spread at most `flatness` of its mean), so that what differs is the lighting
    solution, not what the footprints cover; a note names each point left unchecked."""
    runs = [json.loads(Path(p).read_text()) for p in paths]
    names = list(runs[0]["points"])
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stage", "rmse", "rmse_traced", *names])
        for r in runs:
            rm = "" if r["rmse"] is None else f"{r['rmse']:.2f}"
            rt = "" if r.get("rmse_traced") is None else f"{r['rmse_traced']:.2f}"
            w.writerow([r["stage"], rm, rt,
                        *(f"{r['points'][n]['simulated']:.2f}" for n in names)])
    problems, notes = [], []
    for n in names:
        pts = [r["points"][n] for r in runs]
        if not all(v["footprint"] > 0 and v["footprint_std"] <= flatness * v["footprint"]
                   for v in pts):
            notes.append(f"point {n}: not flat over every stage's footprint: stage spread "
                         "not checked there (each stage is checked against its footprint)")
            continue
        ratio = [v["simulated"] / v["footprint"] for v in pts]
        rel = max(ratio) - min(ratio)
        if rel > spread:
            got = ", ".join(f"{v['simulated']:.1f}" for v in pts)
            over = ", ".join(f"{v['footprint']:.1f}" for v in pts)
            problems.append(f"point {n}: stages give {got} cd/m² over footprints of {over} "
                            f"(ratios spread {rel:.1%} > validation.stage_spread "
                            f"{spread:.0%})")
    return problems, notes


def check_one_solution(problems: Sequence[str]) -> None:
    """ValidationFailed when `summarise` found points whose stages disagree."""
    if problems:
        raise ValidationFailed(
            "stages A-E do not share one lighting solution: " + "; ".join(problems))
