"""The fuzzers' findings stay fixed (fuzz/README.md): every committed crash input in
fuzz/regressions/ through the tool's sanitizer build and through its own harness."""
from __future__ import annotations

import subprocess

import pytest

from conftest import ROOT, run, tool

FUZZ_REGRESSIONS = ROOT / "fuzz" / "regressions"


def test_fuzz_regressions_run_clean(tmp_path, rad_env):
    """Every committed crash input, through the harness's command line (argv + picture):
    the sanitizer build of the tool must exit with a message, never crash. The harness
    format is fuzz/README.md's: argv tokens split by newlines, a NUL, the picture."""
    for f in sorted(FUZZ_REGRESSIONS.glob("*")):
        data = f.read_bytes()
        tool_name = f.name.split("-", 1)[0]
        if tool_name == "rgbe":
            pic = tmp_path / "in.hdr"
            pic.write_bytes(data)
            p = run([tool("rgbecat"), "-i", str(pic)], env=rad_env, check=False)
            assert p.returncode in (0, 1) and b"runtime error" not in p.stderr, (f, p.stderr)
            continue
        args, _, picture = data.partition(b"\0")
        (tmp_path / "in.hdr").write_bytes(picture)
        argv = [a for a in args.decode(errors="replace").split("\n") if a]
        argv = [str(tmp_path / "out.tif") if a == "OUT" else a for a in argv]
        p = run([tool(tool_name), *argv], env=rad_env, check=False, cwd=tmp_path)
        assert p.returncode in (0, 1, 2), (f, p.returncode, p.stderr[-2000:])
        assert b"runtime error" not in p.stderr and b"AddressSanitizer" not in p.stderr, \
            (f, p.stderr[-2000:])


FUZZ_BIN = ROOT / "build" / "fuzz"


@pytest.mark.parametrize("case", sorted(p.name for p in FUZZ_REGRESSIONS.iterdir()))
def test_fuzz_harness_replays_its_regressions(case):
    """Each committed crash input (fuzz/regressions/<harness>-<name>) through its own
    harness (built by `make fuzz-build`, with clang; CI builds them): libFuzzer runs the
    file once and exits 0 when it does not crash."""
    harness = case.split("-", 1)[0]
    exe = FUZZ_BIN / f"fuzz_{harness}"
    if not exe.exists():
        pytest.skip(f"{exe} not built (make fuzz-build, needs clang)")
    p = subprocess.run([str(exe), str(FUZZ_REGRESSIONS / case)], capture_output=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr.decode(errors="replace")[-3000:]
