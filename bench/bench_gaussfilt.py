"""gaussfilt against pfilt: `pfilt -1 -x /3 -y /3 -r .6` on the paper's factor-3 reduction.

Cases: 3840×3840 → 1280×1280, and the paper's 17280×17280 → 5760×5760 (set
GAUSSFILT_BENCH_BIG=0 to skip it, or GAUSSFILT_BENCH_BIG=N for an N×N input instead).
Inputs are synthetic "renders" (smooth shading × per-pixel noise, a bright patch), written
once by Radiance's pvalue (streamed in row blocks) under bench/out/ and kept there.

Timing: wall seconds, median of `repeats` alternating runs. Memory: the peak resident set
(VmHWM from /proc, sampled while the process runs; it only grows, so the last reading is
the peak). wait4's ru_maxrss is not used: a child started from this Python process
inherits the parent's peak (it reports ~the benchmark's own size for every command).
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))          # radpano

import common  # noqa: E402
from radpano.testbed import peak_rss_mib  # noqa: E402
from radpano import radenv  # noqa: E402

GAUSSFILT = common.ROOT / "build" / "bin" / "gaussfilt"


def make_input(path: Path, n: int, env: dict[str, str]) -> Path:
    """An n×n test picture, written by pvalue -r from float rows streamed in blocks."""
    if path.exists():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".part")
    rng = np.random.default_rng(n)
    with open(tmp, "wb") as out:
        p = subprocess.Popen(["pvalue", "-r", "-h", "-df", "-y", str(n), "+x", str(n)],
                             stdin=subprocess.PIPE, stdout=out, env=env)
        x = np.arange(n, dtype=np.float32) / n
        block = 256
        for y0 in range(0, n, block):
            y = (np.arange(y0, min(y0 + block, n), dtype=np.float32) / n)[:, None]
            base = 1 + np.sin(x * 40)[None, :] * np.cos(y * 23)
            rows = np.empty((y.shape[0], n, 3), np.float32)
            for c, s in enumerate((1.0, 0.8, 0.6)):
                rows[..., c] = base * s * (0.5 + rng.random((y.shape[0], n), dtype=np.float32))
            lo, hi = n // 3, n // 3 + n // 50
            if y0 < hi and y0 + block > lo:  # a bright patch (a luminaire)
                rows[max(lo - y0, 0):hi - y0, n // 2:n // 2 + n // 50] *= 500
            p.stdin.write(rows.tobytes())
        p.stdin.close()
        if p.wait() != 0:
            raise RuntimeError("pvalue failed writing the benchmark input")
    tmp.rename(path)
    return path


def run_once(argv: list[str], env: dict[str, str]) -> common.Sample:
    with open(os.devnull, "wb") as null:
        t0 = time.perf_counter()
        p = subprocess.Popen(argv, env=env, stdout=null, stderr=subprocess.PIPE)
        return common.watch(p, argv, t0, peak_rss_mib)


def main() -> None:
    env = radenv.radiance_env("pyradiance")
    if not GAUSSFILT.exists():
        raise SystemExit(f"{GAUSSFILT} missing: make -C tools")
    big = int(os.environ.get("GAUSSFILT_BENCH_BIG", "17280"))
    cases = [(3840, 3)] + ([(big, 2)] if big else [])
    pf = ["pfilt", "-1", "-x", "/3", "-y", "/3", "-r", ".6"]
    for n, repeats in cases:
        t0 = time.perf_counter()
        src = str(make_input(common.OUT / f"gaussfilt_{n}.hdr", n, env))
        print(f"input {n}x{n}: {src} ({os.path.getsize(src) / 2**20:.0f} MiB, "
              f"ready in {time.perf_counter() - t0:.0f} s)")
        variants = [
            ("default", [str(GAUSSFILT), "-x", "/3", "-y", "/3", "-r", ".6"]),
            ("workflow -stack 2 -wrap", [str(GAUSSFILT), "-stack", "2", "-wrap", "-x", "/3",
                                         "-y", "/3", "-r", ".6"]),
            ("-compat -1", [str(GAUSSFILT), "-compat", "-1", "-x", "/3", "-y", "/3", "-r",
                            ".6"]),
        ]
        # alternate: pfilt, then each of ours, `repeats` times (pfilt runs once a round)
        samples: dict[str, list[common.Sample]] = {"pfilt": []}
        for _ in range(repeats):
            samples["pfilt"].append(run_once(pf + [src], env))
            for label, ours in variants:
                samples.setdefault(label, []).append(run_once(ours + [src], env))
        theirs = samples["pfilt"]
        for label, ours in variants:
            mine = samples[label]
            ta = statistics.median(x.seconds for x in mine)
            tb = statistics.median(x.seconds for x in theirs)
            res = {"ours_s": ta, "theirs_s": tb, "speedup": tb / ta,
                   "ours_rss_mib": max(x.max_rss_mib for x in mine),
                   "theirs_rss_mib": max(x.max_rss_mib for x in theirs)}
            common.report(f"{n}x{n} -> {n // 3}x{n // 3} {label} (median of {repeats})", res,
                          " ".join(ours + [src]), " ".join(pf + [src]))

if __name__ == "__main__":
    print(f"machine: {common.machine()}")
    main()
