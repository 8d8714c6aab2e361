"""After a crash the same command resumes (issue 18), and outputs do not depend on where the
workflow runs.

- radpano/snakemake_lock.py on its own: a stale lock is removed, a live run's never (a
  process called snakemake working in the directory, a run on another host, SLURM jobs);
- the workflow: two clean runs in two directories give the same bytes (stage pictures,
  TIFF, PNG, EXR) and no result names the working directory but provenance.json; a run
  killed (SIGKILL to its whole process group, as a power loss) while tiles render: a second
  snakemake beside the live run removes nothing, and after the kill the same command,
  without any flag, completes, renders only the unfinished tiles and gives the same bytes.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import time
from pathlib import Path

import pytest

from radpano import snakemake_lock as sl
from conftest import ROOT
from wfutil import SNAKEMAKE, kill_when, merged, reap, smk

# 32 x 32, three tiles per render (A, os1, os2, os3: twelve tile jobs)
# not calibrated: the model reads too dark (stage V's model check, not what is tested here)
# glare off: these runs test resuming, and the glare study's 48 fisheyes add ~10 s to each
CFG = merged(tiles=3, calibration={"enabled": False, "samples": 1},
             validation={"max_rmse": 1000.0}, glare={"enabled": False})
RES = "results/office"
FINAL = ["A.hdr", "B.hdr", "C.hdr", "D.hdr", "E.hdr", "F.hdr", "E.exr"]
# the pictures' date (the workflow's default is the project's last commit time, which moves
# when someone commits between two of these runs)
ENV = dict(os.environ, SOURCE_DATE_EPOCH="1767225600")


# ------------------------------------------------------------------ the lock, on its own

def fake_lock(workdir: Path) -> list[Path]:
    d = sl.lock_dir(workdir)
    d.mkdir(parents=True)
    (d / "0.input.lock").write_text("scene.rad\n")
    (d / "0.output.lock").write_text("results/office/A.hdr\n")
    return sl.lock_files(workdir)


def fake_snakemake(cwd: Path) -> subprocess.Popen:
    """A process whose argv[0] is `snakemake`, working in cwd (as a live run is)."""
    return subprocess.Popen(["bash", "-c", "exec -a snakemake sleep 60"], cwd=cwd)


def test_no_lock_says_nothing(tmp_path):
    assert sl.clear_stale_lock(tmp_path) == (False, None)


def test_live_run_keeps_its_lock_dead_one_loses_it(tmp_path):
    locks = fake_lock(tmp_path)
    proc = fake_snakemake(tmp_path)
    try:
        time.sleep(0.2)                       # bash has exec'd
        kept, msg = sl.clear_stale_lock(tmp_path)
        assert kept and f"pid {proc.pid}" in msg and "nothing removed" in msg, msg
        assert all(p.exists() for p in locks)
        # the same process in another directory is not this directory's run
        other = tmp_path / "other"
        other.mkdir()
        fake_lock(other)
        assert sl.clear_stale_lock(other)[0] is False
    finally:
        proc.kill()
    os.waitpid(proc.pid, os.WNOHANG)          # maybe still a zombie: not a live run either
    time.sleep(0.1)
    kept, msg = sl.clear_stale_lock(tmp_path)
    assert not kept and "removed a stale Snakemake lock" in msg, msg
    assert not sl.lock_dir(tmp_path).exists()
    proc.wait()


def test_lock_taken_on_another_host_is_kept(tmp_path):
    fake_lock(tmp_path)
    owner = sl.record_owner(tmp_path, pid=4242)
    owner.write_text(json.dumps({"host": "login9.elsewhere", "pid": 4242, "started": "then"}))
    kept, msg = sl.clear_stale_lock(tmp_path)
    assert kept and "login9.elsewhere" in msg and "--unlock" in msg, msg
    assert sl.lock_files(tmp_path)


def test_dead_runs_slurm_jobs_keep_the_lock(tmp_path, monkeypatch):
    """The run is gone but SLURM still runs its jobs in the directory: not stale yet."""
    fake_lock(tmp_path)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    squeue = bin_dir / "squeue"
    squeue.write_text(f"#!/bin/sh\necho '77 /elsewhere'\necho '78 {tmp_path}'\n")
    squeue.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    kept, msg = sl.clear_stale_lock(tmp_path)
    assert kept and "(78)" in msg and "scancel" in msg, msg
    squeue.write_text("#!/bin/sh\necho '77 /elsewhere'\n")
    assert sl.clear_stale_lock(tmp_path)[0] is False


# ------------------------------------------------------------------ the workflow

def finals(workdir: Path) -> list[str]:
    """The stage pictures, the EXR and the device's TIFF and PNG."""
    found = [*FINAL, *(p.name for p in (workdir / RES).glob("E_*.tif")),
             *(p.name for p in (workdir / RES).glob("E_*.png"))]
    assert len(found) == len(FINAL) + 2, found
    return found


def result_files(workdir: Path) -> list[str]:
    return sorted(str(p.relative_to(workdir)) for p in (workdir / RES).rglob("*") if p.is_file())


@pytest.fixture(scope="module")
def clean_runs(tmp_path_factory) -> tuple[Path, Path]:
    """Two clean runs of the whole workflow, in directories of different names and depths."""
    base = tmp_path_factory.mktemp("resume")
    dirs = (base / "one", base / "elsewhere" / "deeper" / "two")
    for d in dirs:
        p = smk(d, CFG, "all", env=ENV)
        assert p.returncode == 0, p.out[-4000:]
    return dirs


@pytest.mark.workflow
def test_two_directories_give_the_same_bytes(clean_runs):
    one, two = clean_runs
    for name in [*finals(one), "overture.amb"]:   # the cache too, dated as the pictures
        assert (one / RES / name).read_bytes() == (two / RES / name).read_bytes(), name
    # nothing in results names the working directory, but provenance.json (and the
    # timings, which differ anyway, name nothing)
    assert result_files(one) == result_files(two)
    for wd in clean_runs:
        for f in result_files(wd):
            data = (wd / f).read_bytes()
            if f.endswith("provenance.json"):
                doc = json.loads(data)
                assert doc["workdir"] == str(wd) and doc["project_dir"] == str(ROOT)
            else:
                assert str(wd).encode() not in data, f
        head = (wd / RES / "A.hdr").read_bytes().split(b"\n\n", 1)[0].decode()
        assert re.search(r"^oconv -f - \S+\.rad", head, re.M), head
        assert "\nCAPDATE= 2026:01:01 00:00:00\nGMT= 2026:01:01 00:00:00\n" in head, head


def tile_benchmarks(workdir: Path) -> dict[str, int]:
    return {f.stem[len("render_"):]: f.stat().st_mtime_ns
            for f in (workdir / RES / "benchmarks").glob("render_*_*.tsv")}


@pytest.mark.workflow
def test_killed_run_resumes_with_the_same_command(clean_runs, tmp_path):
    ref = clean_runs[0]
    wd = tmp_path / "killed"
    wd.mkdir()
    (wd / "test-config.yaml").write_text((ref / "test-config.yaml").read_text())
    cmd = [SNAKEMAKE, "all", "-s", str(ROOT / "Snakefile"), "-d", str(wd), "--cores", "2",
           "--configfile", str(wd / "test-config.yaml")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env=ENV)
    total = 12
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None and not sl.lock_files(wd):
            time.sleep(0.02)
        locks = {p: p.read_bytes() for p in sl.lock_files(wd)}
        assert locks and proc.poll() is None
        # a second snakemake beside the live run: refused, names the run, removes nothing
        beside = smk(wd, CFG, "all", env=ENV)
        assert beside.returncode != 0 and f"pid {proc.pid}" in beside.out \
            and "nothing removed" in beside.out, beside.out[-3000:]
        assert proc.poll() is None and {p: p.read_bytes() for p in sl.lock_files(wd)} == locks
        kill_when(proc, lambda: 2 <= len(tile_benchmarks(wd)) <= total - 3, deadline)
    finally:
        reap(proc)
    time.sleep(0.2)
    assert sl.lock_files(wd), "the killed run left no lock: nothing tested"
    assert not (wd / RES / "E.hdr").exists()
    before = tile_benchmarks(wd)

    again = smk(wd, CFG, "all", env=ENV)  # the same command, no flag
    assert again.returncode == 0, again.out[-4000:]
    assert "removed a stale Snakemake lock" in again.out, again.out[-3000:]
    rendered = {f"{r}_{t}" for r, t in re.findall(r"wildcards: render=(\w+), tile=(\d+)",
                                                   again.out)}
    after = tile_benchmarks(wd)
    assert len(after) == total
    # every unfinished tile rendered; finished ones not, but for those whose job ended
    # between their benchmark and Snakemake's record of them (at most one per core)
    assert set(after) - set(before) <= rendered
    assert 1 <= len(rendered) < total and len(rendered & set(before)) <= 2, (rendered, before)
    for tile in set(before) - rendered:
        assert after[tile] == before[tile], tile
    for name in finals(ref):
        assert (wd / RES / name).read_bytes() == (ref / RES / name).read_bytes(), name


# ------------------------------------------------ a run killed mid-tiles

KILL_CFG = merged(tiles=6, overture={"factor": 0.25}, output={"width": 48, "height": 48},
                  rtrace={"ab": 1, "ad": 128, "as": 64, "ar": 64},
                  calibration={"enabled": False, "samples": 1})
KILL_TARGET = "results/office/A.hdr"


def pixels_of(path: Path) -> bytes:
    return path.read_bytes().split(b"\n\n", 1)[1]


@pytest.mark.workflow
def test_killed_run_resumes(tmp_path):
    """SIGKILL to snakemake and all its children while some tiles are finished and others
    are rendering; the rerun (with the flag snakemake asks for) completes, renders only
    the unfinished tiles, and its picture equals an uninterrupted run's, byte for byte
    (rtrace -u-: the workflow is reproducible)."""
    ref = tmp_path / "ref"
    p = smk(ref, KILL_CFG, KILL_TARGET)
    assert p.returncode == 0, p.out[-3000:]

    wd = tmp_path / "killed"
    wd.mkdir()
    cfg = wd / "test-config.yaml"
    cfg.write_text((ref / "test-config.yaml").read_text())
    cmd = [SNAKEMAKE, KILL_TARGET, "-s", str(ROOT / "Snakefile"), "-d", str(wd), "--cores",
           "2", "--configfile", str(cfg)]
    bench = wd / "results/office/benchmarks"
    # a private TMPDIR, to see that nothing the killed jobs made is left in it
    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    env = dict(os.environ, TMPDIR=str(tmpdir))
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env=env)
    try:
        deadline = time.time() + 120
        # some tiles finished (two: the first has surely been recorded by then), at least
        # two still to come
        kill_when(proc, lambda: 2 <= len(list(bench.glob("render_A_*.tsv"))) <= 4, deadline)
    finally:
        reap(proc)
    time.sleep(0.2)
    assert not (wd / KILL_TARGET).exists()
    # a tile is finished when snakemake recorded it so: a SIGKILL can land after a tile's
    # benchmark file is written and before snakemake marks the job complete; such a tile
    # is incomplete and rightly rendered again. Ask snakemake which tiles it will render.
    dry = smk(wd, KILL_CFG, KILL_TARGET, extra=("--rerun-incomplete", "-n"), env=env)
    if dry.returncode != 0 and "--unlock" in dry.out:       # a stale lock: what it asks for
        assert smk(wd, KILL_CFG, KILL_TARGET, extra=("--unlock",), env=env).returncode == 0
        dry = smk(wd, KILL_CFG, KILL_TARGET, extra=("--rerun-incomplete", "-n"), env=env)
    assert dry.returncode == 0, dry.out[-3000:]
    planned = {f"render_A_{t}.tsv" for t in re.findall(r"render=A, tile=(\d+)", dry.out)}
    done = {f.name: f.stat().st_mtime_ns for f in bench.glob("render_A_*.tsv")
            if f.name not in planned}
    assert 1 <= len(done) < 6, (done, planned)

    again = smk(wd, KILL_CFG, KILL_TARGET, extra=("--rerun-incomplete",), env=env)
    if again.returncode != 0 and "--unlock" in again.out:   # a stale lock: what it asks for
        assert smk(wd, KILL_CFG, KILL_TARGET, extra=("--unlock",), env=env).returncode == 0
        again = smk(wd, KILL_CFG, KILL_TARGET, extra=("--rerun-incomplete",), env=env)
    assert again.returncode == 0, again.out[-3000:]
    for name, mtime in done.items():       # finished tiles were not rendered again
        assert (bench / name).stat().st_mtime_ns == mtime, name
    assert len([line for line in again.out.splitlines() if "rule render_tile:" in line]) \
        == 6 - len(done), again.out[-3000:]
    assert pixels_of(wd / KILL_TARGET) == pixels_of(ref / KILL_TARGET)
    # the killed tiles' private ambient copies (their trap never ran) are gone too
    assert not list(tmpdir.glob("*.amb")) and not list((wd / "results").rglob("*.amb.*"))
    assert not list((wd / "results/office/tiles").glob("*.amb")), "a tile's ambient copy"
