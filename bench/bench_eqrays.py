"""eqrays against cnt | rcalc -f view360stereo.cal, and the effect on a small rtrace render.

1. Ray generation alone, 2048×1024 stereo, to /dev/null: `eqrays -ff` (binary, what the
   workflow uses) and `eqrays -compat -fa` (same text as rcalc) against
   `cnt 1024 2048 | rcalc -f view360stereo.cal`; jittered: `eqrays -ff -j 1.2` against
   the paper's cal (cal/view360stereo_jitter.cal).
2. End to end: stereo renders of a small lit box (1024×512 with -ab 0, 256×128 with
   -ab 1 and an ambient cache), fed by `eqrays -ff | rtrace -ffc` (float rays in) against
   `cnt | rcalc | rtrace -fac`.
Goal (issue 3): ≥ 20× on ray generation.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))          # radpano

import common  # noqa: E402
from radpano import testbed  # noqa: E402
from radpano import radenv  # noqa: E402

EQRAYS = common.ROOT / "build" / "bin" / "eqrays"

SCENE = testbed.LIT_BOX_SCENE


def peak_kib(cmds: list[str], env) -> int:
    """Largest peak RSS (KiB) among the members of a pipeline, each run under GNU time.

    (common.compare's figure comes from wait4 on `sh -c`, whose ru_maxrss starts at the
    size of the forking Python process, ~21 MiB, so it cannot show a small tool.)"""
    out = common.OUT / "eqrays_time.txt"
    parts = []
    for i, c in enumerate(cmds):
        parts.append(f"/usr/bin/time -f %M -o {out}.{i} {c}")
    subprocess.run(" | ".join(parts) + " > /dev/null", shell=True, env=env, check=True)
    kib = [int(Path(f"{out}.{i}").read_text().split()[-1]) for i in range(len(cmds))]
    return max(kib)


def main(repeats: int = 5) -> None:
    env = radenv.radiance_env()
    if not EQRAYS.exists():
        subprocess.run(["make", "-C", str(common.ROOT / "tools")], check=True)
    eq = str(EQRAYS)
    W, H = 2048, 1024
    e = f'"XD:{W};YD:{H};X:0;Y:0;Z:0;IPD:0.06;EX:0;EZ:0"'
    rc = f"cnt {H} {W} | rcalc -f view360stereo.cal -e {e}"
    rcj = f"cnt {H} {W} | rcalc -f view360stereo_jitter.cal -e {e}"
    cases = [
        ("eqrays -ff vs cnt|rcalc (2048x1024 stereo)", f"{eq} -x {W} -y {H} -ff", rc),
        ("eqrays -compat -fa vs cnt|rcalc (same text)", f"{eq} -x {W} -y {H} -compat -fa", rc),
        ("eqrays -ff -j 1.2 vs cnt|rcalc jitter cal", f"{eq} -x {W} -y {H} -ff -j 1.2", rcj),
    ]
    common.OUT.mkdir(parents=True, exist_ok=True)
    for name, ours, theirs in cases:
        res = common.compare(ours, theirs, env, repeats)
        common.report(name, res, ours, theirs)
    if Path("/usr/bin/time").exists():
        mine = peak_kib([f"{eq} -x {W} -y {H} -ff -j 1.2"], env)
        theirs_kib = peak_kib([f"cnt {H} {W}", f"rcalc -f view360stereo.cal -e {e}"], env)
        print(f"peak RSS per process (GNU time): eqrays {mine / 1024:.1f} MiB, "
              f"cnt|rcalc largest member {theirs_kib / 1024:.1f} MiB")

    # end to end: a small render
    rad = common.OUT / "eqrays_box.rad"
    octree = common.OUT / "eqrays_box.oct"
    rad.write_text(SCENE)
    with open(octree, "wb") as f:
        subprocess.run(["oconv", "-f", rad.name], env=env, cwd=common.OUT, stdout=f, check=True)
    for w, h, params in [(1024, 512, "-ab 0"), (256, 128, "-ab 1 -ad 256 -as 64 -aa .1 -ar 64")]:
        rt = f"rtrace -x {w} -y {h} {params} -dj 0"
        e2 = f'"XD:{w};YD:{h};X:0;Y:0;Z:0;IPD:0.06;EX:0;EZ:0"'
        ours = f"{eq} -x {w} -y {h} -ff | {rt} -ffc {octree}"
        theirs = f"cnt {h} {w} | rcalc -f view360stereo.cal -e {e2} | {rt} -fac {octree}"
        res = common.compare(ours, theirs, env, 3)
        common.report(f"render {w}x{h} stereo, rtrace {params}: eqrays -ff|rtrace -ffc vs "
                      "cnt|rcalc|rtrace -fac", res, ours, theirs)

if __name__ == "__main__":
    print(f"machine: {common.machine()}")
    main()
