"""Rule script: lighting.csv and lighting.png — each lighting setting's error against the
converged solution and its cost, after checking the converged solution against path
tracing (radpano/lighting.py: the errors, the check; radpano/figures.py: the plot).

input: settings (one JSON each), points; params: settings, rows, benches (each setting's
benchmark TSV), agreement; output: csv, png; log: the check's verdict and the table.
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import accuracy, figures, lighting  # noqa: E402
from radpano import points as pts  # noqa: E402
from radpano.costs import read_benchmark  # noqa: E402


def run(sm) -> None:
    docs = {s: json.loads(Path(f).read_text())
            for s, f in zip(sm.params.settings, sm.input.settings)}
    measured = {p.name: p.measured for p in pts.load_points(Path(sm.input.points))}
    benches = {s: read_benchmark(sm.params.benches[s])
               for _, _, s in lighting.table_order(sm.params.rows)}
    rows = lighting.table_rows(docs, measured, benches, sm.params.rows)
    try:
        verdict = lighting.check_converged(rows, float(sm.params.agreement))
    except lighting.NotConverged as exc:
        Path(sm.log[0]).write_text(f"{exc}\n")
        raise
    accuracy.write_csv(sm.output.csv, lighting.FIELDS, rows)
    figures.lighting_plot(rows, sm.output.png)
    with open(sm.log[0], "w") as log:
        print(verdict, file=log)
        print(Path(sm.output.csv).read_text(), file=log)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
