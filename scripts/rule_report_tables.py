"""Rule script: the report's validation table (a copy of validation.csv) and one table of
every rule's benchmark (radpano/costs.py write_timings).

input: validation; params: benchmarks (the folder); output: validation, timings.
"""

import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano.costs import write_timings  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    shutil.copyfile(sm.input.validation, sm.output.validation)
    write_timings(sm.params.benchmarks, sm.output.timings)
    Path(sm.log[0]).write_text("ok\n")
