"""Benchmark (issue 9): the mean of a 300-megapixel picture, streamed, exact to RGBE.

A 17320 × 17320 picture (3.0e8 pixels; HARDENING_BENCH_SIDE sets the side) is generated
row by row into a pipe — never on disk, never whole in memory — and reduced to 1 × 1 by
`gaussfilt -x 1 -y 1` (the box filter: the mean of every pixel). Two pictures:

  constant   every pixel the same: the mean must be that pixel, byte for byte;
  rows       even rows one value, odd rows a quarter of it: the exact mean is 0.625 of
             the first, which RGBE holds exactly (mantissa 240.625 -> 240).
A float accumulator over 3e8 pixels stalls once the sum's step exceeds a pixel (at 2^24
pixels' worth); even row sums of 17320 floats drift by ~1e-3, enough to change a
truncated mantissa. gaussfilt sums in double: the output must be the exact mean encoded.

Each case reports the output pixel against the exact mean (computed here in integer
arithmetic), wall time, throughput and gaussfilt's peak RSS (it streams: a few rows).
With HARDENING_BENCH_PFILT=1, Radiance's `pfilt -1 -x 1 -y 1` runs on the same stream too.
Usage: python bench/bench_hardening.py   (or bench/run.py hardening)
"""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))                 # radpano
from radpano import radenv  # noqa: E402
from radpano.testbed import rle_const_row  # noqa: E402

GAUSSFILT = ROOT / "build" / "bin" / "gaussfilt"
RGBECAT = ROOT / "build" / "bin" / "rgbecat"


def value(px: bytes) -> list[Fraction]:
    """Exact decoded channels: (m + 0.5) · 2^(E − 136)."""
    if px[3] == 0:
        return [Fraction(0)] * 3
    return [(Fraction(2 * m + 1, 2)) * Fraction(2) ** (px[3] - 136) for m in px[:3]]


def encode(v: list[Fraction]) -> bytes:
    """Radiance's encoding of an exact value (truncating mantissas)."""
    m = max(v)
    if m <= Fraction(1, 10 ** 32):
        return b"\0\0\0\0"
    e = 0
    while m >= Fraction(2) ** e:
        e += 1
    while m < Fraction(2) ** (e - 1):
        e -= 1
    # m in [2^(e-1), 2^e): mantissa c · 256 / 2^e
    return bytes([int(c * 256 / Fraction(2) ** e) for c in v] + [e + 128])


def run_case(name: str, side: int, rows: list[bytes], cmd: list[str], env) -> dict:
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {side} +X {side}\n".encode()
    lines = [rle_const_row(side, r) for r in rows]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, env=env)

    def feed():
        try:
            p.stdin.write(header)
            chunk = 256
            for y0 in range(0, side, chunk):
                p.stdin.write(b"".join(lines[y % len(lines)] for y in range(y0, min(side, y0 + chunk))))
            p.stdin.close()
        except BrokenPipeError:
            pass

    th = threading.Thread(target=feed)
    th.start()
    out = p.stdout.read()       # stdin belongs to the feeder: no communicate()
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)     # this process's own peak RSS
    p.returncode = os.waitstatus_to_exitcode(status)
    th.join()
    dt = time.perf_counter() - t0
    rss = ru.ru_maxrss / 1024
    if p.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed: {err.decode(errors='replace')}")
    pixel = out.split(b"\n\n", 1)[1].split(b"\n", 1)[1]
    if pixel[:2] == b"\x02\x02":    # RLE would need width >= 8: 1 x 1 is flat
        raise RuntimeError("unexpected RLE output")
    vals = [value(r) for r in rows]
    exact = [sum(v[c] for v in vals) / len(vals) for c in range(3)]  # side even: exact
    want = encode(exact)
    return {"case": name, "tool": Path(cmd[0]).name, "pixels": side * side,
            "seconds": round(dt, 2), "Mpx_per_s": round(side * side / dt / 1e6, 1),
            "peak_rss_mib": round(rss, 1), "output": pixel[:4].hex(),
            "exact_mean_encoded": want.hex(), "exact": pixel[:4] == want}


def main() -> None:
    env = radenv.radiance_env("pyradiance")
    if not GAUSSFILT.exists():
        raise SystemExit(f"{GAUSSFILT} missing: make -C tools")
    side = int(os.environ.get("HARDENING_BENCH_SIDE", "17320"))
    side -= side % 2
    cases = {"constant": [b"\x9a\x80\x61\x83"],
             "rows": [b"\xc0\x90\x60\x90", b"\xc0\x90\x60\x8e"]}     # E 144 and 142: 1/4
    tools = [[str(GAUSSFILT), "-x", "1", "-y", "1"]]
    if os.environ.get("HARDENING_BENCH_PFILT"):
        tools.append(["pfilt", "-1", "-x", "1", "-y", "1"])
    ok = True
    for name, rows in cases.items():
        for cmd in tools:
            r = run_case(name, side, rows, cmd, env)
            ok &= r["exact"] or r["tool"] != "gaussfilt"
            print("  " + "  ".join(f"{k} {v}" for k, v in r.items()), flush=True)
    if not ok:
        raise SystemExit("gaussfilt's mean is not exact to RGBE quantisation")


if __name__ == "__main__":
    main()
