"""The cache step: where stage F's and D's render CPU goes: rays, or the ambient values the overture left out.

Every render starts from a copy of the overture's ambient file and adds the values its own
rays need that the overture's one ray per output pixel did not make. For one tile of D's
render (render_os3 tile 0) and of F's first pass (threshold 8, pass 0, tile 0), in a
finished run of the runs step (bench/out/adaptive_<size>/), this runs the workflow's own
command for that job twice in a scratch folder (bench/out/adaptive_cache_<size>/):

  cold: as the workflow runs it, from the overture's ambient file;
  warm: again, from the ambient file the cold run left (the values its rays need are there).

It prints each run's CPU seconds (user + system, the timed() wrapper's figures), how many
bytes of ambient values the run added to the file it started from, and the CPU per ray
after rtrace's start-up (an rtrace given no rays, same options). The cold-minus-warm CPU
is what making the missing ambient values cost; the warm CPU per ray is what a ray costs.

The commands are snakemake's own (`snakemake -n -p --forcerun` of the two rules in the
run's folder), run unchanged except that D's tile keeps its ambient file (the rule
deletes it at exit).

    ADAPTIVE_STEPS=cache ADAPTIVE_SIZES="256 512" .venv/bin/python bench/run.py adaptive
"""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from radpano import costs, radenv

from .shared import OUT, RES, ROOT, SNAKEMAKE, asked_sizes, run_dir

JOBS = {"D tile 0": ("tiles/os3_0.hdr", "render_os3_0"),
        "F pass 0 tile 0": ("F/t8/tiles/pass0_0.smp", "F_trace_t8_0_0")}
RULES = ["render_tile", "adaptive_trace"]
KEEP_AMB = "trap 'rm -f $amb' EXIT; "


def shell_commands(run: Path, targets: list[str]) -> dict[str, str]:
    """snakemake's shell command of each job, keyed by its CPU file's name."""
    # the targets first: --configfile and --forcerun take every word after them
    p = subprocess.run([SNAKEMAKE, *targets, "-n", "-p", "-s", str(ROOT / "Snakefile"),
                        "-d", str(run), "--cores", "1", "--rerun-triggers", "mtime",
                        "--configfile", str(run / "bench-config.yaml"), "--forcerun", *RULES],
                       capture_output=True, text=True, check=True)
    cmds = {}
    for line in p.stdout.splitlines():
        if line.startswith("Shell command: "):
            m = re.search(r"2> results/office/cpu/(\S+)\.txt$", line)
            if m:
                cmds[m.group(1)] = line.removeprefix("Shell command: ")
    return cmds


def scratch_of(run: Path, size: int) -> Path:
    """A folder whose results/office/ links the run's inputs and holds its own outputs."""
    s = OUT / f"adaptive_cache_{size}"
    shutil.rmtree(s, ignore_errors=True)
    res, src = s / RES, run / RES
    for d in ("cpu", "logs", "tiles", "F/t8/tiles"):
        (res / d).mkdir(parents=True)
    for name in ("scene", "pmap", "plan.json"):
        (res / name).symlink_to(src / name)
    (res / "F/t8/pass0.list").symlink_to(src / "F/t8/pass0.list")
    shutil.copyfile(src / "overture.amb", res / "overture.amb")
    return s


def rays_of(cmd: str, scratch: Path) -> int:
    """The rays a job's command traces: its rows times the width, or its list's lines there."""
    x = int(re.search(r"eqrays -x (\d+)", cmd).group(1))
    y0, y1 = map(int, re.search(r"-rows (\d+) (\d+)", cmd).groups())
    m = re.search(r"-list (\S+)", cmd)
    if not m:
        return x * (y1 - y0)
    rows = [int(line.split()[0]) for line in (scratch / m.group(1)).read_text().splitlines()
            if line.strip()]
    return sum(y0 <= r < y1 for r in rows)


def amb_file(cmd: str) -> str:
    m = re.search(r"-af (\S+) ", cmd)
    amb = m.group(1)
    if amb == "$amb":
        amb = re.search(r"amb=(\S+);", cmd).group(1)
    return amb


def run_job(cmd: str, scratch: Path, env: dict[str, str], cpu_name: str) -> float:
    subprocess.run(["bash", "-c", cmd], cwd=scratch, env=env, check=True)
    c = costs.read_cpu(str(scratch / RES / "cpu" / f"{cpu_name}.txt"))
    return c["cpu_time"]


def startup_cpu(cmd: str, scratch: Path, env: dict[str, str]) -> float:
    """rtrace's CPU with the job's options and no rays (the octree, photon map, cache)."""
    rt = cmd[cmd.index("| rtrace ") + 2: cmd.index(" > ")]
    rt = re.sub(r"-af \S+ ", "-af startup.amb ", rt)
    timed = (f"cp {RES}/overture.amb startup.amb; TIMEFORMAT='%U %S'; "
             f"{{ time {rt} < /dev/null > /dev/null 2>&1; }} 2> startup.txt")
    subprocess.run(["bash", "-c", timed], cwd=scratch, env=env, check=True)
    user, sys_ = (float(v) for v in (scratch / "startup.txt").read_text().split())
    return user + sys_


def main() -> None:
    sizes = asked_sizes("256")
    env = radenv.radiance_env()
    for size in sizes:
        run = run_dir(size)
        if not (run / RES / "F/t8/pass0.list").exists():
            raise SystemExit(f"no finished run of the runs step with threshold 8 at {run}")
        cmds = shell_commands(run, [f"{RES}/{t}" for t, _ in JOBS.values()])
        scratch = scratch_of(run, size)
        over = (scratch / RES / "overture.amb").stat().st_size
        print(f"{size} x {size}: the overture's ambient file {over} bytes")
        for label, (_, cpu_name) in JOBS.items():
            if cpu_name not in cmds:
                raise SystemExit(f"snakemake printed no command for {cpu_name} in {run}")
            cmd = cmds[cpu_name]
            if KEEP_AMB in cmd:
                cmd = cmd.replace(KEEP_AMB, "")
            amb = scratch / amb_file(cmd)
            rays = rays_of(cmd, scratch)
            start = startup_cpu(cmd, scratch, env)
            cold = run_job(cmd, scratch, env, cpu_name)
            added_cold = amb.stat().st_size - over
            # warm: the same command from the file the cold run left
            shutil.copyfile(amb, scratch / RES / "overture.amb")
            grown = amb.stat().st_size
            warm = run_job(cmd, scratch, env, cpu_name)
            added_warm = amb.stat().st_size - grown
            shutil.copyfile(run / RES / "overture.amb", scratch / RES / "overture.amb")
            print(f"  {label:16s} {rays:8d} rays  start-up {start:5.2f} s  cold {cold:7.2f} s "
                  f"(+{added_cold} bytes, {100 * added_cold / over:.1f} % of the overture's)"
                  f"  warm {warm:7.2f} s (+{added_warm} bytes)  per ray: cold "
                  f"{1e6 * (cold - start) / rays:6.1f} µs, "
                  f"warm {1e6 * (warm - start) / rays:6.1f} µs")
