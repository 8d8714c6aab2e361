"""Shared fixtures: where the C tools are, Radiance's environment, tiny pictures."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))                  # the radpano package

from radpano import hdrio, radenv  # noqa: E402

# Tests run the sanitizer build when it exists (make test builds it), else the plain one.
ASAN_BIN = ROOT / "build" / "asan" / "bin"
PLAIN_BIN = ROOT / "build" / "bin"
BIN = Path(os.environ.get("RADPANO_BIN", ASAN_BIN if ASAN_BIN.is_dir() else PLAIN_BIN))


@pytest.fixture(scope="session")
def bin_dir() -> Path:
    return BIN


def tool(name: str) -> str:
    path = BIN / name
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make tools asan` (make test does)")
    return str(path)


@pytest.fixture(scope="session")
def rad_env() -> dict[str, str]:
    env = radenv.radiance_env("pyradiance")
    env["RADPANO_RADIANCE"] = "pyradiance"
    radenv.check_radiance(env)
    return _sanitizer_env(env)


def _sanitizer_env(env: dict[str, str]) -> dict[str, str]:
    env.setdefault("ASAN_OPTIONS", "abort_on_error=0:detect_leaks=1")
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
    return env


# normtiff's mesopic weight at brightness code 442, which overflows its byte (undefined in
# C; docs/DESIGN.md §C): what each Radiance's build gives (test_devtone checks it), so
# that devtone -compat -mes442 equals that normtiff everywhere
MES442 = {"pyradiance": 255, "source": 0}


def radiance_or_skip(source: str) -> dict[str, str]:
    """Radiance's environment for `source` (radenv.radiance_env), RADPANO_RADIANCE naming
    it. The Radiance built from source may be missing (no source was reachable): then the
    test skips, saying why — or fails, where RADPANO_REQUIRE_SOURCE_RADIANCE=1 (CI after a
    build)."""
    try:
        env = radenv.radiance_env(source)
    except radenv.RadianceNotFound as exc:
        if os.environ.get("RADPANO_REQUIRE_SOURCE_RADIANCE") == "1":
            pytest.fail(str(exc))
        pytest.skip(str(exc))
    env["RADPANO_RADIANCE"] = source
    return env


@pytest.fixture(scope="session", params=["pyradiance", "source"], ids=["wheel", "source"])
def rad_both(request) -> dict[str, str]:
    """Radiance's environment, once for the pinned wheel's Radiance (6.0a) and once for
    the one `make radiance` built from source (6.0.2): the compatibility suites run
    against both (radiance_or_skip)."""
    env = radiance_or_skip(request.param)
    radenv.check_radiance(env)
    return _sanitizer_env(env)


def run(cmd, env=None, input=None, check=True, **kw) -> subprocess.CompletedProcess:
    """Run a command; on unexpected failure show its stderr in the assertion."""
    p = subprocess.run(cmd, env=env, input=input, capture_output=True, **kw)
    if check and p.returncode != 0:
        err = p.stderr.decode(errors="replace") if isinstance(p.stderr, bytes) else p.stderr
        raise AssertionError(f"{cmd} exited {p.returncode}:\n{err}")
    return p


def write_hdr(path: Path, rgb: np.ndarray, env: dict[str, str], header: list[str] | None = None):
    """Write an H×W×3 float picture with Radiance's own pvalue (flat or RLE as it chooses)."""
    hdrio.write_with_pvalue(path, rgb, env, header)


def read_hdr(path: Path, env: dict[str, str]) -> np.ndarray:
    """Decode a picture with Radiance's pvalue into H×W×3 float64 (values as stored)."""
    return hdrio.read_with_pvalue(path, env)
