"""What a job cost: its exact CPU file and its Snakemake benchmark.

Contract: `read_cpu` reads a job's CPU file (rules/common.smk's TIMED: bash's `time` of
the whole pipeline, 'wall user sys'), `read_benchmark` the last row of its Snakemake
benchmark TSV, `job_cost` both for a job of a results folder. A missing file raises
FileNotFoundError and a malformed one ValueError, each naming the file and what is wrong.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path


def read_benchmark(path: str) -> dict[str, float]:
    """The last row of a Snakemake benchmark TSV: cpu_time, s, max_rss."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"benchmark {path} is missing (was its job run in this "
                                "work directory?)")
    with open(p, newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    if not rows:
        raise ValueError(f"benchmark {path} has no rows")
    row = rows[-1]

    def num(key: str) -> float:
        v = row.get(key, "NA")
        return float(v) if v not in ("NA", "", None) else math.nan

    return {"cpu_time": num("cpu_time"), "s": num("s"), "max_rss": num("max_rss")}


def read_cpu(path: str) -> dict[str, float]:
    """A job's exact cost from its CPU file (rules/common.smk TIMED: bash's `time` of the
    whole pipeline): wall seconds and user + system CPU seconds."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"CPU file {path} is missing (was its job run in this work "
                                "directory?)")
    fields = p.read_text().split()
    if len(fields) != 3:
        raise ValueError(f"CPU file {path}: expected 'wall user sys', got {fields!r}")
    wall, user, system = map(float, fields)
    return {"s": wall, "cpu_time": user + system}


def job_cost(results: str, job: str | None) -> dict[str, float]:
    """A job's cpu_time and s from its exact CPU file (results/cpu/<job>.txt), max_rss from
    its Snakemake benchmark (results/benchmarks/<job>.tsv); no job, no cost."""
    if job is None:
        return {"cpu_time": 0.0, "s": 0.0, "max_rss": 0.0}
    return {**read_cpu(f"{results}/cpu/{job}.txt"),
            "max_rss": read_benchmark(f"{results}/benchmarks/{job}.tsv")["max_rss"]}
