"""Running the workflow on a tiny office config in a scratch work directory."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import yaml

from conftest import ROOT

SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")

TINY = {
    "output": {"width": 32, "height": 32},
    "rtrace": {"ab": 1, "aa": 0.25, "ar": 32, "ad": 128, "as": 64, "lr": 6, "lw": 0.01},
    "calibration": {"enabled": True, "samples": 2},
}


def smk(workdir: Path, config: dict, *targets: str, extra: tuple[str, ...] = (),
        env: dict | None = None) -> subprocess.CompletedProcess:
    workdir.mkdir(parents=True, exist_ok=True)
    cfg = workdir / "test-config.yaml"
    # the wheel unless a test names another Radiance: the tests compare the workflow's
    # pictures with the wheel's own tools (conftest.rad_env); the default `auto` would take
    # make radiance's build where CI made one (the source-built tests name `source`)
    cfg.write_text(yaml.safe_dump({"radiance": "pyradiance", **config}))
    # targets first: --configfile takes every argument after it
    cmd = [SNAKEMAKE, *targets, "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "--cores",
           "2", *extra, "--configfile", str(cfg)]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    p.out = p.stdout + p.stderr       # snakemake prints some errors on stdout
    return p


def merged(**over) -> dict:
    cfg = json.loads(json.dumps(TINY))
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(cfg.get(k), dict):
            cfg[k].update(v)
        else:
            cfg[k] = v
    return cfg


def copy_run(src: Path, dst: Path) -> Path:
    """A copy of a finished run's work directory (results, Snakemake's records), for a test
    that runs more targets on it without touching the shared run (conftest.tiny_all)."""
    shutil.copytree(src, dst, symlinks=True)
    return dst


def run_ok(workdir: Path, config: dict, *targets: str) -> Path:
    p = smk(workdir, config, *targets)
    assert p.returncode == 0, p.out[-4000:]
    return workdir


def job_counts(out: str) -> dict[str, int]:
    """The 'Job stats' table of a snakemake (dry) run: rule -> number of jobs."""
    counts: dict[str, int] = {}
    lines = out.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("Job stats:"):
            for row in lines[i + 3:]:
                parts = row.split()
                if len(parts) != 2 or not parts[1].isdigit() or parts[0] == "total":
                    break
                counts[parts[0]] = int(parts[1])
            break
    return counts


def kill_when(proc: subprocess.Popen, ready: Callable[[], bool], deadline: float) -> None:
    """Polls ready() every 20 ms until it holds (or the deadline passes), then kills the
    run's whole process group with SIGKILL — the power goes. Fails if the run ended first."""
    while time.time() < deadline and proc.poll() is None:
        if ready():
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)


def reap(proc: subprocess.Popen) -> None:
    """A killed run's end, for a test's `finally`: its process group killed if it is still
    there, the run waited for."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()
