"""gaussfilt on a 20000×10000 over-under picture read from a pipe: wall time and peak memory.

Two cases, each on the same stream (the picture never exists as a file):
- the workflow's options, `-stack 2 -wrap -x /3 -y /3 -r .6` (one pass over the rows);
- two-pass `-compat -x /3 -y /3 -r .6` (pfilt's exposure pass: a pipe is spooled to a
  temporary file first).

The input: 16 different noisy rows (1–4 in each channel, a bright patch on some), RLE
encoded once by Radiance's pvalue and cycled for all 10000 rows by a feeder thread, so
that producing the stream costs next to nothing and the figures are gaussfilt's own.
Memory: the peak resident set (VmHWM from /proc, sampled while gaussfilt runs; it only
grows, so the last reading is the peak). `PIPE_BENCH_REPEATS` (default 1) repeats each
case and reports the median time.

    .venv/bin/python bench/run.py pipe
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))          # radpano

import common  # noqa: E402
from radpano import hdrio  # noqa: E402
from radpano import radenv  # noqa: E402
from radpano.testbed import peak_rss_mib  # noqa: E402

GAUSSFILT = common.ROOT / "build" / "bin" / "gaussfilt"
W, H = 20000, 10000
ROWS = 16


def encoded_rows(env: dict[str, str]) -> list[bytes]:
    """ROWS different rows of width W, each as its RLE bytes (pvalue's encoding)."""
    rng = np.random.default_rng(20000)
    rgb = 1 + 3 * rng.random((ROWS, W, 3))
    rgb[::5, W // 2:W // 2 + 400] *= 500               # a luminaire on some rows
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "rows.hdr"
        hdrio.write_with_pvalue(path, rgb, env)
        data = path.read_bytes()
    start = data.index(b"\n\n") + 2
    start = data.index(b"\n", start) + 1                 # past the resolution line
    body = data[start:]
    rows, pos = [], 0
    for _ in range(ROWS):                                # each RLE row: 4 channel runs
        end = pos + 4
        for _c in range(4):
            n = 0
            while n < W:
                code = body[end]
                if code > 128:
                    n, end = n + code - 128, end + 2
                else:
                    n, end = n + code, end + 1 + code
        rows.append(body[pos:end])
        pos = end
    if pos != len(body) or any(r[:2] != b"\x02\x02" for r in rows):
        raise RuntimeError("pvalue's rows are not the RLE rows expected")
    return rows


def run_once(argv: list[str], rows: list[bytes], env: dict[str, str]) -> common.Sample:
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {H} +X {W}\n".encode()
    t0 = time.perf_counter()
    p = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, env=env)

    def feed() -> None:
        p.stdin.write(header)
        for y in range(H):
            p.stdin.write(rows[y % ROWS])
        p.stdin.close()

    feeder = threading.Thread(target=feed)
    feeder.start()
    try:
        return common.watch(p, argv, t0, peak_rss_mib)
    finally:
        feeder.join()


def main() -> None:
    env = radenv.radiance_env("pyradiance")
    if not GAUSSFILT.exists():
        raise SystemExit(f"{GAUSSFILT} missing: make -C tools")
    repeats = int(os.environ.get("PIPE_BENCH_REPEATS", "1"))
    rows = encoded_rows(env)
    print(f"input: {W}x{H} from a pipe, {sum(map(len, rows)) * H // ROWS / 2**20:.0f} MiB "
          f"of RLE rows ({W * H * 12 / 2**20:.0f} MiB as float RGB)")
    cases = [("workflow", [str(GAUSSFILT), "-stack", "2", "-wrap", "-x", "/3", "-y", "/3",
                           "-r", ".6"]),
             ("two-pass -compat", [str(GAUSSFILT), "-compat", "-x", "/3", "-y", "/3", "-r",
                                   ".6"])]
    for label, argv in cases:
        got = [run_once(argv, rows, env) for _ in range(repeats)]
        print(f"{label:18s} {statistics.median(s.seconds for s in got):7.2f} s, peak "
              f"{max(s.max_rss_mib for s in got):.1f} MiB   ({' '.join(argv[1:])}, "
              f"median of {repeats})")


if __name__ == "__main__":
    print(f"machine: {common.machine()}")
    main()
