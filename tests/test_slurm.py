"""The workflow on a real single-node SLURM (bin/slurm-local) through profiles/slurm.

Runs where SLURM can be started: as root (bin/slurm-local installs the Debian packages
when missing), or as any user while bin/slurm-local is already running. Elsewhere the
tests are skipped, saying why. The SLURM that the tests start, they stop.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml

from radpano import hdrio
from conftest import ROOT

pytestmark = pytest.mark.workflow

SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")
SLURM_LOCAL = ROOT / "bin" / "slurm-local"
SLURM_DIR = Path(os.environ.get("RADPANO_SLURM_DIR", "/tmp/radpano-slurm"))
# stage A's picture and its validation: the part of the DAG every version of the workflow has
TARGETS = ("results/office/A.hdr", "results/office/validation_A.csv")
TIMEOUT = 300          # s for one workflow run; a job SLURM cannot place pends for ever

TINY = {
    "output": {"width": 32, "height": 32},
    "rtrace": {"ab": 1, "aa": 0.25, "ar": 32, "ad": 128, "as": 64, "lr": 6, "lw": 0.01},
    "calibration": {"enabled": True, "samples": 2},
    "validation": {"max_rmse": 1000.0},
    "tiles": 2,        # still several tile jobs, all running at once on a 2-CPU node
}


def slurm_env() -> dict[str, str]:
    env = dict(os.environ)
    env["SLURM_CONF"] = str(SLURM_DIR / "slurm.conf")
    # the srun that puts SLURM_CONF back for the job side (see bin/slurm-local)
    env["PATH"] = os.pathsep.join([str(SLURM_DIR / "bin"), env["PATH"], "/usr/sbin", "/sbin"])
    return env


def slurm_local(cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SLURM_LOCAL), cmd], capture_output=True, text=True,
                          env=slurm_env(), timeout=600)


@pytest.fixture(scope="module")
def slurm():
    """A running single-node SLURM; stopped afterwards if this fixture started it."""
    if slurm_local("status").returncode == 0:
        yield slurm_env()                    # someone's own instance: use it, leave it running
        return
    if os.geteuid() != 0:
        pytest.skip("needs SLURM: not root, so bin/slurm-local cannot install or start it "
                    "(run `sudo bin/slurm-local start` first to test as this user)")
    if shutil.which("slurmctld", path=slurm_env()["PATH"]) is None and not shutil.which("apt-get"):
        pytest.skip("SLURM is not installed and there is no apt-get to install it with")
    t0 = time.monotonic()
    p = slurm_local("start")
    assert p.returncode == 0, f"bin/slurm-local start failed:\n{p.stdout}\n{p.stderr}"
    print(f"slurm-local start: {time.monotonic() - t0:.1f} s")
    try:
        yield slurm_env()
    finally:
        p = slurm_local("stop")
        assert p.returncode == 0, p.stderr
        assert slurm_local("status").returncode != 0, "SLURM still running after stop"


def start_smk(workdir: Path, config: dict, *extra: str, env: dict | None = None):
    workdir.mkdir(parents=True, exist_ok=True)
    cfg = workdir / "test-config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    # targets first: --configfile takes every argument after it
    cmd = [SNAKEMAKE, *TARGETS, "-s", str(ROOT / "Snakefile"), "-d", str(workdir), *extra,
           "--configfile", str(cfg)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)


def finish(proc: subprocess.Popen, env: dict | None = None) -> tuple[int, str]:
    try:
        out, _ = proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        queue = subprocess.run(["squeue", "--states=all", "-o", "%i %j %T %R"],
                               capture_output=True, text=True, env=env).stdout if env else ""
        pytest.fail(f"snakemake ran past {TIMEOUT} s; squeue:\n{queue}\n{out[-3000:]}")
    return proc.returncode, out


def slurm_run_args() -> tuple[str, ...]:
    # keep the SLURM logs of successful jobs too: they show which rules each job ran
    return ("--profile", str(ROOT / "profiles" / "slurm"), "--slurm-keep-successful-logs")


def job_counts(out: str) -> dict[str, int]:
    """The 'Job stats' table of a snakemake run: rule -> number of jobs."""
    counts: dict[str, int] = {}
    lines = out.splitlines()
    start = lines.index("Job stats:") + 3
    for row in lines[start:]:
        parts = row.split()
        if len(parts) != 2 or not parts[1].isdigit() or parts[0] == "total":
            break
        counts[parts[0]] = int(parts[1])
    return counts


def submitted(out: str) -> dict[str, Path]:
    """SLURM job id -> its SLURM log, from the executor's 'submitted' lines."""
    return {m[1]: Path(m[2]) for m in
            re.finditer(r"submitted with SLURM jobid (\d+) \(log: (.+?)\)", out)}


def scontrol_job(job_id: str, env: dict) -> dict[str, str]:
    out = subprocess.run(["scontrol", "show", "job", "-o", job_id], capture_output=True,
                         text=True, env=env, check=True).stdout
    return dict(f.split("=", 1) for f in out.split() if "=" in f)


@pytest.fixture(scope="module")
def runs(slurm, tmp_path_factory):
    """Four runs of the tiny DAG, in two rounds so that SLURM's queue waits overlap: first,
    side by side, one through SLURM, a local one, and one through SLURM whose first running
    render tile is cancelled (as a pre-emption: test_cancelled_tile_job_is_retried); then a
    copy of the first with validation.max_rmse so small that its validate job fails."""
    base = tmp_path_factory.mktemp("slurm")
    t0 = time.monotonic()
    slurm_proc = start_smk(base / "slurm", TINY, *slurm_run_args(), env=slurm)
    local_proc = start_smk(base / "local", TINY, "--cores", "2")
    cancel_wd = base / "cancelled"
    cancel_proc = start_smk(cancel_wd, TINY, *slurm_run_args(), env=slurm)
    with ThreadPoolExecutor(3) as pool:        # read all three outputs while they run
        f_slurm = pool.submit(finish, slurm_proc, slurm)
        f_local = pool.submit(finish, local_proc)
        f_cancel = pool.submit(finish, cancel_proc, slurm)
        cancelled = cancel_a_render_tile(cancel_wd, f_cancel, slurm)
        rc, out = f_slurm.result()
        rc_l, out_l = f_local.result()
        rc_c, out_c = f_cancel.result()
    assert rc == 0, out[-5000:]
    assert rc_l == 0, out_l[-5000:]
    print(f"tiny DAG on SLURM, twice (one with a tile cancelled), beside the local run: "
          f"{time.monotonic() - t0:.1f} s")

    failing = base / "failing"
    shutil.copytree(base / "slurm", failing, symlinks=True)
    assert (failing / "results/office/validation_A.csv").exists()
    cfg = json.loads(json.dumps(TINY))
    cfg["validation"]["max_rmse"] = 0.001
    t1 = time.monotonic()
    # no retries: the profile's (for jobs the scheduler ends) would submit validate again
    rc_f, out_f = finish(start_smk(failing, cfg, *slurm_run_args(), "--retries", "0",
                                   env=slurm), slurm)
    print(f"failing run on SLURM: {time.monotonic() - t1:.1f} s")
    return {"slurm": base / "slurm", "out": out, "local": base / "local",
            "failing": failing, "rc_failing": rc_f, "out_failing": out_f,
            "cancelled": cancel_wd, "cancelled_job": cancelled, "rc_cancelled": rc_c,
            "out_cancelled": out_c}


def cancel_a_render_tile(wd: Path, running, slurm: dict) -> str | None:
    """scancel the first render tile job of the run in wd seen running; its id (None if
    the run ended, or TIMEOUT passed, before one ran). `running`: the run's future."""
    deadline = time.monotonic() + TIMEOUT
    while not running.done() and time.monotonic() < deadline:
        q = subprocess.run(["squeue", "-h", "-t", "R", "-o", "%i %k %Z"], capture_output=True,
                           text=True, env=slurm).stdout.split("\n")
        for line in q:
            parts = line.split()
            if len(parts) == 3 and parts[1].startswith("rule_render_tile") \
                    and parts[2] == str(wd):
                subprocess.run(["scancel", parts[0]], env=slurm, check=True)
                return parts[0]
        time.sleep(0.2)
    return None


def test_jobs_ran_as_slurm_jobs(runs, slurm):
    out = runs["out"]
    counts = job_counts(out)
    jobs = submitted(out)
    run_id = re.search(r"SLURM run ID: (\S+)", out)[1]
    assert jobs, out[-3000:]
    # every SLURM job: this run's, finished, in the work directory
    for job_id in jobs:
        info = scontrol_job(job_id, slurm)
        assert info["JobState"] == "COMPLETED", info
        assert info["JobName"] == run_id and info["WorkDir"] == str(runs["slurm"]), info
    # squeue (no accounting: it keeps finished jobs for MinJobAge) lists exactly these
    q = subprocess.run(["squeue", "--states=all", "--name", run_id, "-h", "-o", "%i"],
                       capture_output=True, text=True, env=slurm, check=True).stdout.split()
    assert sorted(q) == sorted(jobs)
    # each rule job of the DAG ran inside one of them (grouped rules share one SLURM job),
    # but for the workflow's localrules (bookkeeping): they run beside snakemake itself, or,
    # grouped with a cluster rule, inside the group's job, where (like every rule the job's
    # inner snakemake runs) they are logged as "localrule"
    localrules = {"all", "stage_unfiltered", "validation_summary", "provenance",
                  "export_png", "export_exr", "viewer_page", "stage_adaptive",
                  "adaptive_samples"}
    ran: dict[str, int] = {}
    for log in jobs.values():
        text = log.read_text()
        names = re.findall(r"^rule (\w+):$", text, flags=re.M)
        names += [r for r in re.findall(r"^localrule (\w+):$", text, flags=re.M)
                  if r in localrules]
        for rule in names:
            ran[rule] = ran.get(rule, 0) + 1
    for rule in re.findall(r"^localrule (\w+):$", out, flags=re.M):
        assert rule in localrules, rule
        ran[rule] = ran.get(rule, 0) + 1
    assert ran == counts, (ran, counts)
    print(f"{sum(counts.values())} rule jobs in {len(jobs)} SLURM jobs: {counts}")


def split_picture(path: Path, workdir: Path) -> tuple[list[str], bytes]:
    """Header lines and the bytes after the resolution line. Masked in the header: the work
    directory (the octree's oconv line names it), the tiles' private copies of the overture
    (`-af /tmp/tmp.XXXXXXXXXX.amb`, from mktemp) and the render's date (CAPDATE, GMT)."""
    data = path.read_bytes()
    head, _, rest = data.partition(b"\n\n")
    res, _, pixels = rest.partition(b"\n")
    text = head.decode().replace(str(workdir), "<WORKDIR>")
    text = re.sub(r"\S*/tmp\.[A-Za-z0-9]{6,}\S*", "<MKTEMP>", text)
    text = re.sub(r"^(CAPDATE|GMT)=.*$", r"\1=<DATE>", text, flags=re.M)
    return text.splitlines() + [res.decode()], pixels


def test_outputs_match_a_local_run(runs, rad_env):
    s, l = runs["slurm"] / "results/office", runs["local"] / "results/office"
    # deterministic steps: identical bytes
    for f in ("scene/luminaires_nominal.rad", "scene/luminaire_nominal.dat"):
        assert (s / f).read_bytes() == (l / f).read_bytes(), f
    hs, ps = split_picture(s / "A.hdr", runs["slurm"])
    hl, pl = split_picture(l / "A.hdr", runs["local"])
    assert hs == hl                                   # the same commands, the same size
    if any(" -u-" in line for line in hs if line.startswith("rtrace")):
        # correlated sampling: rtrace is deterministic, the pictures are the same bytes
        assert ps == pl
        assert (s / "validation_A.csv").read_text() == (l / "validation_A.csv").read_text()
    else:
        # rtrace's default -u+ seeds its Monte Carlo sampling afresh each run (two local runs
        # differ the same way): same picture within the noise of a 32 x 32, -ab 1 render
        a = hdrio.luminance(hdrio.read_with_pvalue(s / "A.hdr", rad_env))
        b = hdrio.luminance(hdrio.read_with_pvalue(l / "A.hdr", rad_env))
        assert abs(a.mean() / b.mean() - 1) < 0.03
        assert np.median(np.abs(a - b) / np.maximum(b, 1e-3)) < 0.06
        va = json.loads((s / "validation_A.json").read_text())
        vb = json.loads((l / "validation_A.json").read_text())
        assert va["passed"] and vb["passed"]
        assert va["rmse"] == pytest.approx(vb["rmse"], rel=0.25, abs=2.0)


def test_failing_job_fails_the_workflow_without_output(runs, slurm):
    """validate exceeding its threshold on SLURM: the run fails, validate's outputs are gone
    (they were there, from the successful run this one starts from), the render stays."""
    rc, out = runs["rc_failing"], runs["out_failing"]
    res = runs["failing"] / "results/office"
    assert rc != 0, out[-3000:]
    jobs = submitted(out)
    assert len(jobs) == 1, out[-3000:]                    # only validate had to run again
    (job_id, log), = jobs.items()
    assert scontrol_job(job_id, slurm)["JobState"] == "FAILED"
    assert f"SLURM-job '{job_id}' failed" in out
    assert "exceeds validation.max_rmse = 0.001" in log.read_text()
    assert not (res / "validation_A.csv").exists()
    assert not (res / "validation_A.json").exists()
    assert (res / "A.hdr").exists()


def test_cancelled_tile_job_is_retried(runs, slurm):
    """scancel of a running render tile (as a pre-emption or a time-out would end it): the
    profile's retries submit it again, the run completes with the uninterrupted local
    run's picture (the module's local run, same config)."""
    wd, cancelled, rc, out = (runs["cancelled"], runs["cancelled_job"], runs["rc_cancelled"],
                              runs["out_cancelled"])
    assert cancelled is not None, "no render tile job seen running:\n" + out[-3000:]
    assert rc == 0, out[-5000:]
    assert scontrol_job(cancelled, slurm)["JobState"] == "CANCELLED"
    assert f"SLURM-job '{cancelled}' failed" in out, out[-3000:]
    tiles = [j for j in submitted(out)
             if scontrol_job(j, slurm).get("Comment", "").startswith("rule_render_tile")]
    assert len(tiles) == 3 and cancelled in tiles, out[-5000:]     # two tiles and the retry
    local = runs["local"]
    hl, pl = split_picture(local / "results/office/A.hdr", local)
    hc, pc = split_picture(wd / "results/office/A.hdr", wd)
    assert hc == hl and pc == pl
