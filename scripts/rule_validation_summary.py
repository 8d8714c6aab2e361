"""Rule script: validation.csv across the stages, and the one-lighting-solution check."""
import csv
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import validation  # noqa: E402


def summarise(paths: list[str], out_csv: str, spread: float) -> list[str]:
    """Writes the table; returns the problems (points whose stages disagree)."""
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


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    problems = summarise(list(sm.input), sm.output[0], sm.params.spread)
    with open(sm.log[0], "w") as log:
        print(Path(sm.output[0]).read_text(), file=log)
        print("\n".join(problems) or "stages agree", file=log)
    if problems:
        raise validation.ValidationFailed(
            "stages A-E do not share one lighting solution: " + "; ".join(problems))
