"""Global photon maps: mkpmap run so that two runs give the same photons, and timed.

mkpmap seeds its photon tracing from fixed states plus `-apr` (0), but it always forks its
distribution processes, and each one reseeds the C library's random() from its own process
id (in 6.0: `srandom(randSeed + getpid())`, for the size of its photon heap buffer), so
two runs store different photons. In a new PID namespace the process ids are the same
every run, and so are the photons: `unshare --user --map-root-user --pid --fork` (no root
needed where the kernel allows unprivileged user namespaces, as Debian's does). Where it
does not, mkpmap runs as it is and the result says it is not reproducible.

    python scripts/pmap.py OUT.gpm OCTREE PHOTONS [--predistribution 0.02] [--cpu FILE]
"""

import argparse
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

UNSHARE = ["unshare", "--user", "--map-root-user", "--pid", "--fork"]


class PmapError(RuntimeError):
    """mkpmap failed or was given bad settings."""


def isolation(env: dict[str, str]) -> list[str]:
    """The unshare prefix when it works here, else [] (probed with `true`)."""
    if shutil.which("unshare", path=env.get("PATH")) is None:
        return []
    p = subprocess.run([*UNSHARE, "true"], env=env, capture_output=True)
    return UNSHARE if p.returncode == 0 else []


def command(out: Path | str, octree: Path | str, photons: int,
            predistribution: float = 0.02, seed: int = 0) -> list[str]:
    """mkpmap's command line for a global photon map (one process: -n 1; seed: -apr, 0 is
    mkpmap's own)."""
    if photons < 1000:
        raise PmapError(f"photons {photons}: at least 1000 (mkpmap stores a few per pass)")
    if not 0 < predistribution <= 1:
        raise PmapError(f"predistribution {predistribution}: must be in (0, 1]")
    return ["mkpmap", "-n", "1", "-apD", f"{predistribution:g}",
            *(["-apr", str(seed)] if seed else []), "-apg", str(out), str(photons),
            str(octree)]


def build(out: Path | str, octree: Path | str, photons: int, env: dict[str, str],
          predistribution: float = 0.02, log=None, seed: int = 0) -> dict:
    """Build the photon map into `out` (removed again if mkpmap fails; its header names
    the file, so it is written under its own name).

    Returns {"reproducible", "wall_s", "user_s", "sys_s", "command"}."""
    out = Path(out)
    out.unlink(missing_ok=True)
    pre = isolation(env)
    cmd = command(out, octree, photons, predistribution, seed)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run([*pre, *cmd], env=env, capture_output=True, text=True)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if log is not None:
        print(" ".join([*pre, *cmd]), file=log)
        print(p.stderr.strip(), file=log)
    if p.returncode != 0 or not out.exists():
        out.unlink(missing_ok=True)
        raise PmapError(f"mkpmap exited {p.returncode} on {octree} ({photons} photons): "
                        f"{p.stderr.strip()[-500:]}")
    return {"reproducible": bool(pre), "wall_s": wall,
            "user_s": after.ru_utime - before.ru_utime,
            "sys_s": after.ru_stime - before.ru_stime, "command": cmd}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("out")
    ap.add_argument("octree")
    ap.add_argument("photons", type=int)
    ap.add_argument("--predistribution", type=float, default=0.02)
    ap.add_argument("--cpu", help="write 'wall_s user_s sys_s' here")
    ns = ap.parse_args(argv)
    try:
        r = build(ns.out, ns.octree, ns.photons, dict(os.environ), ns.predistribution,
                  sys.stderr)
    except PmapError as exc:
        print(f"pmap: {exc}", file=sys.stderr)
        return 1
    if ns.cpu:
        Path(ns.cpu).write_text(f"{r['wall_s']:.3f} {r['user_s']:.3f} {r['sys_s']:.3f}\n")
    if not r["reproducible"]:
        print("pmap: no PID namespace here (unshare): the photons differ from run to run",
              file=sys.stderr)
    return 0


def _rule(sm) -> None:
    import json  # noqa: PLC0415
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import plan as planner  # noqa: PLC0415
    doc = json.loads(Path(sm.input.plan).read_text())
    lt = doc.get("lighting", {})
    with open(sm.log[0], "w") as log:
        if not planner.uses_photon_map(sm.input.plan):
            # the plan traces every bounce with -ab: an empty file keeps the DAG fixed
            Path(sm.output.pmap).write_bytes(b"")
            Path(sm.output.cpu).write_text("0 0 0\n")
            print(f"no photon map: the plan's method is {lt.get('method')} "
                  f"({lt.get('reason')})", file=log)
            return
        r = build(sm.output.pmap, sm.input.oct, int(lt["photons"]), dict(os.environ),
                  float(lt["predistribution"]), log)
        Path(sm.output.cpu).write_text(f"{r['wall_s']:.3f} {r['user_s']:.3f} {r['sys_s']:.3f}\n")
        print(f"{lt['photons']} photons in {r['user_s'] + r['sys_s']:.2f} s CPU; "
              + ("reproducible (own PID namespace)" if r["reproducible"] else
                 "NOT reproducible: no PID namespace here, the photons differ run to run"),
              file=log)


if "snakemake" in globals():
    _rule(snakemake)  # noqa: F821
elif __name__ == "__main__":
    sys.exit(main())
