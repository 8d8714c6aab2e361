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


def rtrace_illuminance(run: Path, ray: str, env: dict[str, str]) -> float:
    """rtrace -I (lx) of a finished run's calibrated octree with its plan's options, from
    the run's work directory: `ray` "x y z dx dy dz"; the illuminance of its RGB
    irradiance (179 times the luminance weights), not its red channel's."""
    from radpano.plan import plan_options
    opts = plan_options(run / "plan.json", None)
    out = subprocess.run(["rtrace", "-h", "-I", *opts, str(run / "scene/calibrated.oct")],
                         input=ray + "\n", capture_output=True, text=True, env=env,
                         check=True, cwd=run.parents[2]).stdout
    return float(hdrio.luminance(np.array([float(x) for x in out.split()[:3]])))


def forward_illuminance(lum: np.ndarray) -> list[float]:
    """Each eye's cosine-weighted sum over the hemisphere ahead (+X, the centre column) of
    an over-under luminance picture (H x W, cd/m²), times each pixel's solid angle: the
    vertical illuminance it gives (lx), the left eye's first."""
    h, w = lum.shape
    half = h // 2
    r, c = np.meshgrid(np.arange(half), np.arange(w), indexing="ij")
    az = 2 * np.pi * ((w - 1) / 2 - c) / w
    top = ((half - r) / half - 0.5) * np.pi
    alt = top - np.pi / (2 * half)
    cos = np.maximum(0, np.cos(alt) * np.cos(az))
    om = 2 * np.pi / w * (np.sin(top) - np.sin(top - np.pi / half))
    return [float((lum[e * half:(e + 1) * half] * cos * om).sum()) for e in (0, 1)]


# ------------------------------------------------------------------ tiers and the shared run
# `workflow`: the test runs Snakemake (a whole run or a dry run), itself or through a
# fixture. `make test-fast` leaves these out (-m "not workflow"); there a test that starts
# Snakemake unmarked fails, naming itself (the tier cannot quietly grow to minutes).

# `browser`: drives Chromium (every test that takes a `browser` fixture is marked so here);
# `render`: renders a scene with Radiance beyond a few seconds (the lighting method
# comparisons). make test-fast runs neither: what is left is the C tools against
# Radiance's own and the Python units.

def pytest_configure(config):
    config.addinivalue_line("markers", "workflow: runs Snakemake (left out by make test-fast)")
    config.addinivalue_line("markers", "browser: drives Chromium (left out by make test-fast)")
    config.addinivalue_line("markers", "render: renders a scene for more than a few seconds "
                            "(left out by make test-fast)")
    if "not workflow" in (config.option.markexpr or ""):
        _refuse_snakemake()


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "browser" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.browser)
    # the longest files first, so that two workers (make test: pytest -n 2 --dist
    # loadfile) do not end on one long file each started last
    first = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda it: first.get(Path(str(it.fspath)).name, len(first)))


# measured (pytest --durations, 2 cores): the files that take a minute or more
LONGEST_FIRST = ["test_slurm.py", "test_stages.py", "test_viewer.py", "test_presets.py",
                 "test_viewer_lighting.py", "test_viewer_glare.py", "test_resume.py",
                 "test_workflow.py", "test_daylight_closed_form.py", "test_lighting.py",
                 "test_accuracy.py"]


def _refuse_snakemake() -> None:
    real_init = subprocess.Popen.__init__

    def init(self, args, *a, **kw):
        argv = [str(x) for x in (args if isinstance(args, (list, tuple)) else [args])]
        if argv and (Path(argv[0]).name == "snakemake" or argv[1:3] == ["-m", "snakemake"]):
            raise RuntimeError(f"{os.environ.get('PYTEST_CURRENT_TEST', '?')} starts Snakemake "
                               "but is not marked `workflow` (pytestmark or @pytest.mark.workflow)")
        real_init(self, args, *a, **kw)

    subprocess.Popen.__init__ = init


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium (radpano.viewer_browser), one per module; skipped without it.
    test_viewer.py has its own (the Chromium its `chromium()` installs)."""
    pytest.importorskip("playwright.sync_api")
    from radpano import viewer_browser
    if viewer_browser.find_chromium() is None:
        pytest.skip("chromium is missing: run bin/ensure-chromium (make test does)")
    with viewer_browser.launch_browser() as b:
        yield b


@pytest.fixture(scope="session")
def tiny_all(tmp_path_factory) -> Path:
    """`snakemake all` on the tiny office (wfutil.TINY), once per session, for every module
    that only reads its results (test_stages, test_workflow, test_viewer). Under xdist the
    workers share one run: the first to get here runs it, the others wait on its lock.
    Read it, never write into it: a test that runs another target copies it first
    (wfutil.copy_run)."""
    import fcntl
    from wfutil import TINY, smk
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent                     # the folder all workers' temp dirs share
    wd, done = root / "tiny_all", root / "tiny_all.done"
    with open(root / "tiny_all.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            p = smk(wd, TINY, "all")
            assert p.returncode == 0, p.out[-4000:]
            done.write_text("ok\n")
    return wd
