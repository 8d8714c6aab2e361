"""Rule script: image error and cost of stage / sweep pictures against the reference
(radpano/accuracy.py: the table; radpano/costs.py: what a picture cost).

input: reference (and the pictures); params: entries, and rules/common.smk's
ERROR_PARAMS (cpu_dir, bench_dir, sizes, the jobs of each render, edge_fraction);
output: the CSV; log: a copy of it.
"""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import accuracy  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    rows = accuracy.error_table(sm.params.entries, sm.input.reference, dict(sm.params.items()),
                                dict(os.environ))
    accuracy.write_csv(sm.output[0], accuracy.FIELDS, rows)
    with open(sm.log[0], "w") as log:
        print(Path(sm.output[0]).read_text(), file=log)
