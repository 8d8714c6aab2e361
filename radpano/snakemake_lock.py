"""Snakemake's lock on a work directory, after a crash: remove it when stale, never when live.

Snakemake locks a work directory (.snakemake/locks/N.input.lock, N.output.lock) for the
length of a run and refuses to start while a lock names files of its DAG ("Directory cannot
be locked ... --unlock"). A run killed outright (power loss, SIGKILL, a login node going
down) leaves its lock behind. The Snakefile calls clear_stale_lock() while it is read, before
Snakemake takes its own lock (the `onstart` hook runs after that, too late), and records the
lock's owner (host, pid) from `onstart` with record_owner().

A lock is left alone, with a one-line message saying why, when
  - a Snakemake process on this machine has the directory as its working directory (the run
    itself, or one of its jobs);
  - it was taken on another host (a second login node): that run cannot be seen from here;
  - SLURM still has jobs of this user queued or running in the directory (jobs of the run
    that died: they go on writing into it).
Otherwise it is removed, with a one-line message. Run by hand:

    python bin/snakemake_lock.py [WORKDIR]      (exit 0: no lock or removed; 1: kept)
"""
from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import time
from pathlib import Path

PREFIX = "radpano:"
OWNER_GLOB = "radpano-owner-*.json"     # beside Snakemake's lock files: removed with them


def lock_dir(workdir: Path) -> Path:
    return workdir / ".snakemake" / "locks"


def lock_files(workdir: Path) -> list[Path]:
    """Snakemake's own lock files (the names its file persistence reads)."""
    d = lock_dir(workdir)
    if not d.is_dir():
        return []
    return sorted(p for p in d.iterdir()
                  if re.fullmatch(r"[0-9]+\.(input|output)\.lock", p.name) and p.is_file())


def host() -> str:
    return socket.gethostname()


def record_owner(workdir: Path, pid: int | None = None) -> Path:
    """Note which process took the lock (called from the Snakefile's onstart)."""
    pid = os.getpid() if pid is None else pid
    d = lock_dir(workdir)
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"radpano-owner-{host()}-{pid}.json"
    path.write_text(json.dumps({"host": host(), "pid": pid,
                                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}) + "\n")
    return path


def owners(workdir: Path) -> list[dict]:
    found = []
    for p in sorted(lock_dir(workdir).glob(OWNER_GLOB)):
        try:
            rec = json.loads(p.read_text())
            found.append({"host": str(rec["host"]), "pid": int(rec["pid"]),
                          "started": str(rec.get("started", "?"))})
        except (OSError, ValueError, KeyError, TypeError):
            continue             # half-written by a run killed in onstart: no owner known
    return found


def is_snakemake(argv: list[str]) -> bool:
    """`snakemake ...`, `python .../bin/snakemake ...` or `python -m snakemake ...`."""
    head = [os.path.basename(a) for a in argv[:3]]
    if "snakemake" in head:
        return True
    return any(a == "-m" and b == "snakemake" for a, b in zip(argv, argv[1:]))


def live_snakemakes(workdir: Path, exclude: set[int]) -> list[tuple[int, str]]:
    """(pid, command line) of the Snakemake processes on this machine working in workdir
    (Snakemake changes into its -d directory; its jobs run there too). Zombies and processes
    whose directory cannot be read (other users') do not count."""
    try:
        target = os.stat(workdir)
    except OSError:
        return []
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) in exclude:
            continue
        try:
            argv = (entry / "cmdline").read_bytes().decode(errors="replace").split("\0")
            if not is_snakemake([a for a in argv if a]):
                continue
            st = os.stat(entry / "cwd")
            state = re.search(r"^State:\s+(\S)", (entry / "status").read_text(), re.M)
        except OSError:
            continue
        if (st.st_dev, st.st_ino) == (target.st_dev, target.st_ino) and \
                not (state and state[1] in "ZX"):
            found.append((int(entry.name), " ".join(a for a in argv if a)))
    return found


def slurm_jobs(workdir: Path) -> list[str]:
    """Ids of this user's SLURM jobs, queued or running, whose working directory is
    workdir (a dead run's jobs go on); [] where there is no SLURM to ask."""
    squeue = shutil.which("squeue")
    if squeue is None:
        return []
    try:
        p = subprocess.run([squeue, "-h", "-u", str(os.getuid()), "-t", "PD,R,CG,S",
                            "-o", "%i %Z"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return []
    if p.returncode != 0:
        return []
    real = os.path.realpath(workdir)
    return [line.split(None, 1)[0] for line in p.stdout.splitlines()
            if len(line.split(None, 1)) == 2 and os.path.realpath(line.split(None, 1)[1]) == real]


def remove_lock(workdir: Path) -> None:
    """What `snakemake --unlock` does: the whole lock folder goes."""
    shutil.rmtree(lock_dir(workdir), ignore_errors=True)


def clear_stale_lock(workdir: Path, self_pid: int | None = None) -> tuple[bool, str | None]:
    """(lock still there, one-line message or None when there was no lock)."""
    workdir = Path(workdir)
    if not lock_files(workdir):
        return False, None
    me = os.getpid() if self_pid is None else self_pid
    where = str(workdir.resolve())
    live = live_snakemakes(workdir, {me})
    if live:
        # the run that took the lock first, when it noted itself, then its jobs
        taker = {o["pid"] for o in owners(workdir) if o["host"] == host()}
        live.sort(key=lambda pc: (pc[0] not in taker, pc[0]))
        pid, cmd = live[0]
        more = f" (and {len(live) - 1} more of its processes)" if len(live) > 1 else ""
        return True, (f"{PREFIX} {where} is locked by a running Snakemake, pid {pid}{more}: "
                      f"{cmd[:120]}; nothing removed")
    elsewhere = [o for o in owners(workdir) if o["host"] != host()]
    if elsewhere:
        o = elsewhere[0]
        return True, (f"{PREFIX} {where} is locked by a run on host {o['host']} (pid {o['pid']}, "
                      f"started {o['started']}), which cannot be checked from here; nothing "
                      f"removed (if that run is gone: snakemake --unlock)")
    jobs = slurm_jobs(workdir)
    if jobs:
        return True, (f"{PREFIX} {where} is locked and SLURM jobs of an earlier run are still "
                      f"queued or running there ({' '.join(jobs[:10])}); nothing removed: "
                      f"wait for them or scancel them, then run again")
    mine = [o for o in owners(workdir) if o["host"] == host()]
    by = (f"pid {mine[0]['pid']}, started {mine[0]['started']}" if mine
          else "no Snakemake process works there")
    remove_lock(workdir)
    return False, f"{PREFIX} removed a stale Snakemake lock in {where} ({by}; no longer running)"
