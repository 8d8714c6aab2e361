"""devtone vs normtiff: the paper's tone mapping of a stereo panorama (stage T).

Both map the same synthetic over-under HDR panorama (a smooth room-like luminance field
of about 1–500 cd/m², coloured, with noise and small 2e5 cd/m² luminaires; histogram
adjustment, not its linear fallback, maps it) with
the Quest 2 primaries: normtiff as the paper ran it (-h -s -p ...), devtone in its
default float mode with the same flags (and once with -w -stack 2), and devtone -compat.
Sizes: 3840×3840 and 5760×5760 (the platform maximum). Run: python bench/run.py devtone
(DEVTONE_BENCH_CALLGRIND=1 adds instruction counts, a figure the machine's load does not
move; DEVTONE_BENCH_SIZES and DEVTONE_BENCH_REPEATS change sizes and repeats).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))          # radpano

import common  # noqa: E402
from radpano import radenv  # noqa: E402
from radpano.hdrio import to_rgbe  # noqa: E402

QUEST2 = ".708 .292 .170 .797 .131 .046 .3127 .3290"
SIZES = [int(s) for s in os.environ.get("DEVTONE_BENCH_SIZES", "3840 5760").split()]
REPEATS = int(os.environ.get("DEVTONE_BENCH_REPEATS", "3"))


def make_picture(path: Path, n: int, rgbecat: str) -> None:
    """An n×n over-under panorama, written flat then RLE-encoded by rgbecat (cached)."""
    if path.exists():
        return
    rng = np.random.default_rng(n)
    flat = path.with_suffix(".flat.hdr")
    half = n // 2
    with open(flat, "wb") as fp:
        fp.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + f"-Y {n} +X {n}\n".encode())
        x = np.linspace(0, 2 * np.pi, n, endpoint=False)
        for y0 in range(0, n, 256):
            rows = np.arange(y0, min(n, y0 + 256))
            lat = ((rows % half) + 0.5) / half * np.pi - np.pi / 2
            base = 0.3 + 0.25 * np.sin(lat)[:, None] + 0.1 * np.cos(3 * x)[None, :]
            # walls 1…500 cd/m² (smoothly varying, with noise), luminaires 2e5 cd/m²
            lum = np.exp(6.0 * base + rng.normal(0, 0.3, (len(rows), n)) - 1.5) * 0.05
            lamp = (np.sin(lat)[:, None] > 0.93) & (np.cos(4 * x)[None, :] > 0.9)
            lum = np.where(lamp, 1100.0, lum)
            col = np.stack([1.0 + 0.2 * np.cos(x + 1)[None, :].repeat(len(rows), 0),
                            np.ones((len(rows), n)),
                            0.9 + 0.2 * np.sin(2 * x)[None, :].repeat(len(rows), 0)], -1)
            fp.write(to_rgbe((lum[..., None] * col).astype(np.float64)).tobytes())
    with open(path, "wb") as out:
        subprocess.run([rgbecat, str(flat)], stdout=out, check=True)
    flat.unlink()


def cpu_seconds(cmd: str, env: dict[str, str], repeats: int) -> float:
    """Median user + system CPU seconds of a command (the machine may be shared: CPU time
    is what the wall time would be on an idle core, for a single-threaded run)."""
    samples = []
    for _ in range(repeats):
        p = subprocess.Popen(["sh", "-c", cmd], env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        _, status, ru = os.wait4(p.pid, 0)
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"benchmark command failed: {cmd}")
        samples.append(ru.ru_utime + ru.ru_stime)
    samples.sort()
    return samples[len(samples) // 2]


def instructions(cmd: str, env: dict[str, str]) -> int:
    """Instructions executed (valgrind callgrind): a count the machine's load does not
    change. Slow (about 50x), so only with DEVTONE_BENCH_CALLGRIND=1."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cg.out"
        p = subprocess.run(["sh", "-c", f"valgrind --tool=callgrind --callgrind-out-file={out} "
                            f"{cmd}"], env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            raise RuntimeError(f"callgrind failed: {cmd}\n{p.stderr[-2000:]}")
        m = re.search(r"Collected\s*:\s*(\d+)", p.stderr)
        return int(m.group(1)) if m else 0


def main() -> None:
    env = radenv.radiance_env("pyradiance")
    root = HERE.parent
    dev = root / "build" / "bin" / "devtone"
    rgbecat = root / "build" / "bin" / "rgbecat"
    for tool in (dev, rgbecat):
        if not tool.exists():
            raise SystemExit(f"{tool} is missing: run `make -C tools`")
    common.OUT.mkdir(parents=True, exist_ok=True)
    print(f"machine: {common.machine()}")
    for n in SIZES:
        pic = common.OUT / f"devtone_room_{n}.hdr"
        make_picture(pic, n, str(rgbecat))
        o1, o2 = common.OUT / "devtone_ours.tif", common.OUT / "devtone_theirs.tif"
        theirs = f"normtiff -h -s -p {QUEST2} {pic} {o2}"
        for label, flags in (("default", ""), ("default -w -stack 2", "-w -stack 2 "),
                             ("-compat", "-compat ")):
            ours = f"{dev} -h -s {flags}-p {QUEST2} {pic} {o1} 2>/dev/null"
            res = common.compare(ours, theirs, env, repeats=REPEATS)
            common.report(f"devtone {label} {n}x{n}", res, ours, theirs)
            one = ours.replace(f"{dev} ", f"{dev} -threads 1 ", 1)
            c_ours, c_theirs = cpu_seconds(one, env, REPEATS), cpu_seconds(theirs, env, REPEATS)
            print(f"  CPU (user+sys, ours with -threads 1): ours {c_ours:.3f} s, theirs "
                  f"{c_theirs:.3f} s, ratio {c_theirs / c_ours:.2f}x; load average "
                  f"{os.getloadavg()[0]:.1f}")
            if os.environ.get("DEVTONE_BENCH_CALLGRIND") == "1":
                i_ours = instructions(one.replace(" 2>/dev/null", ""), env)
                i_theirs = instructions(theirs, env)
                print(f"  instructions (callgrind): ours {i_ours / 1e9:.3f} G, theirs "
                      f"{i_theirs / 1e9:.3f} G, ratio {i_theirs / max(i_ours, 1):.2f}x")
        if os.environ.get("DEVTONE_BENCH_KEEP") is None:
            for p in (o1, o2):
                p.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
