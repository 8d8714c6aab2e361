"""Benchmark helpers: time and peak memory of one command, side by side with another.

Each benchmark runs our tool and the Radiance tool it replaces on the same input,
alternating, and reports the median wall time, the ratio, and the peak resident memory
of each. Commands run under build/bin/maxrss (bench/maxrss.c, built by `make bench`): a
tiny launcher whose wait4 ru_maxrss is the largest process of the shell pipeline. (From
Python directly the figure would start at Python's own size: a forked child inherits it.)
"""
from __future__ import annotations

import os
import platform
import resource
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "out"


@dataclass
class Sample:
    seconds: float
    max_rss_mib: float


MAXRSS = ROOT / "build" / "bin" / "maxrss"


def run_once(cmd: str, env: dict[str, str], stdout_path: Path | None = None) -> Sample:
    """Run `cmd` with sh -c; wall seconds and the peak RSS (MiB) of its largest process."""
    if not MAXRSS.exists():
        raise RuntimeError(f"{MAXRSS} is missing: run `make bench` (it builds it)")
    out = open(stdout_path, "wb") if stdout_path else subprocess.DEVNULL
    with tempfile.NamedTemporaryFile("r", suffix=".maxrss") as fig:
        try:
            p = subprocess.run([str(MAXRSS), fig.name, cmd], env=env, stdout=out,
                               stderr=subprocess.PIPE)
        finally:
            if stdout_path:
                out.close()
        figures = fig.read().split()
    if p.returncode != 0 or len(figures) != 2:
        err = p.stderr.decode(errors="replace")
        raise RuntimeError(f"benchmark command failed ({p.returncode}): {cmd}\n{err}")
    return Sample(float(figures[0]), int(figures[1]) / 1024.0)


def compare(ours: str, theirs: str, env: dict[str, str], repeats: int = 3) -> dict[str, float]:
    """Alternate the two commands `repeats` times; medians, ratio and peak memory."""
    a, b = [], []
    for _ in range(repeats):
        a.append(run_once(ours, env))
        b.append(run_once(theirs, env))
    ta = statistics.median(s.seconds for s in a)
    tb = statistics.median(s.seconds for s in b)
    return {
        "ours_s": ta,
        "theirs_s": tb,
        "speedup": tb / ta if ta > 0 else float("inf"),
        "ours_rss_mib": max(s.max_rss_mib for s in a),
        "theirs_rss_mib": max(s.max_rss_mib for s in b),
    }


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return f"{platform.node()}: {cpu}, {os.cpu_count()} cores, {mem:.0f} GiB, {platform.platform()}"


def report(name: str, res: dict[str, float], ours: str, theirs: str) -> str:
    line = (f"{name}: ours {res['ours_s']:.3f} s / {res['ours_rss_mib']:.1f} MiB, "
            f"theirs {res['theirs_s']:.3f} s / {res['theirs_rss_mib']:.1f} MiB, "
            f"speed-up {res['speedup']:.2f}x")
    print(line)
    print(f"  ours:   {ours}\n  theirs: {theirs}")
    return line


def rusage_children() -> resource.struct_rusage:
    return resource.getrusage(resource.RUSAGE_CHILDREN)


def watch(p: subprocess.Popen, argv: list[str], t0: float,
          peak_rss_mib: Callable[[int], float | None]) -> Sample:
    """Polls a running process's resident memory every 5 ms until it exits; its wall time
    since t0 and that peak. Raises with its stderr when it failed."""
    peak = 0.0
    while p.poll() is None:
        peak = max(peak, peak_rss_mib(p.pid) or 0.0)
        time.sleep(0.005)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{argv} failed: {p.stderr.read().decode(errors='replace')}")
    return Sample(dt, peak)
