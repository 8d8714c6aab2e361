"""Rule script: the report's validation table (a copy of validation.csv) and one table of
every rule's benchmark (rule, wildcards in the file name, s, cpu_time, max_rss)."""

import csv
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano.costs import read_benchmark  # noqa: E402


def timings(folder: str, out: str) -> None:
    with open(out, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["benchmark", "wall_s", "cpu_s", "max_rss_mb"])
        for p in sorted(Path(folder).glob("*.tsv")):
            b = read_benchmark(str(p))
            w.writerow([p.stem, f"{b['s']:.6g}", f"{b['cpu_time']:.6g}", f"{b['max_rss']:.6g}"])


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    shutil.copyfile(sm.input.validation, sm.output.validation)
    timings(sm.params.benchmarks, sm.output.timings)
    Path(sm.log[0]).write_text("ok\n")
