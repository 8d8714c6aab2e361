"""Rule script: accuracy.png from accuracy.csv — image error vs CPU seconds for the stages
and the sweep (radpano/figures.py accuracy_plot)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import accuracy, figures  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    figures.accuracy_plot(accuracy.read_table(sm.input[0]), sm.output[0])
    Path(sm.log[0]).write_text("ok\n")
