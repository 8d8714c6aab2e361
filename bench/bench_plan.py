"""The simulation plan (issue 8) on the office: reference-point luminances and CPU time.

1. Paper quality: the paper's full rtrace set against the plan's options with -ab pinned to
   the paper's 3 (so only what the plan switches off differs: -dr 0, no -dp, -ss 0, -st 1,
   -lr 3). Same points, same rays, one rtrace process each; luminance difference per point
   and CPU seconds (user + sys of rtrace).
2. The bounce rule, at reduced ambient quality (-aa .2 -ar 64 -ad 256 -as 128, so that
   16 bounces finish): -ab 3 (the paper's), the plan's -ab, and -ab 16 as a near-converged
   reference; each point's luminance as a fraction of the reference beside the energy
   balance's prediction 1 - rho^(n+1), and CPU seconds (-lw 1e-4 for -ab 16, so that the
   weight limit does not end its deep bounces).

Every run uses -u- (correlated sampling, as config.yaml does): with rtrace's default -u+
two runs of the same options differ by the Monte Carlo noise (about 1% per point here).
Measured (2 shared cores, 5 points x 1 ray, -u-): paper set 337.9 s CPU, plan with -ab 3
pinned 345.0 s, luminances identical at every point (with -u+: 334 / 350 s, 0.18%, noise);
reduced quality -ab 3 / 8 / 16: 1.7 / 6.2 / 10.5 s, 0.611 / 0.889 / 1 of the -ab 16
luminance (energy balance 0.515 / 0.824 / 1).

The luminaires are the nominal ies2rad output (flux factor 1): every comparison is relative.
Run: `.venv/bin/python bench/bench_plan.py [--samples N] [--skip-paper]` (paper quality
takes minutes of CPU per run), or `make bench`.
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))          # radpano

import common  # noqa: E402
from radpano import hdrio  # noqa: E402
from radpano import plan as pl  # noqa: E402
from radpano import points as pts  # noqa: E402
from radpano import radenv  # noqa: E402
from radpano import testbed  # noqa: E402

SCENE = common.ROOT / "scenes" / "office"
OUT = common.OUT / "plan"
PAPER = {"dt": 0.05, "dj": 0, "ds": 0.15, "dc": 0.75, "dr": 3, "dp": 512, "st": 0.15,
         "ab": 3, "aa": 0.1, "ar": 512, "ad": 4096, "as": 2048, "lr": 8, "lw": 0.005}
REDUCED = {"aa": 0.2, "ar": 64, "ad": 256, "as": 128}


def build(env: dict[str, str]) -> tuple[Path, Path, dict]:
    """The office's luminaires (ies2rad, placed) and its frozen octree under bench/out/plan."""
    OUT.mkdir(parents=True, exist_ok=True)
    sc = testbed.build_office(OUT, env)
    return OUT / "office.oct", OUT / "luminaires.rad", sc


def rays(sc: dict, samples: int) -> tuple[list[str], str]:
    plist = pts.load_points(SCENE / sc["points"])
    vp = np.asarray(sc["viewpoint"], dtype=float)
    lines = []
    for p in plist:
        for d in pts.spot_directions(np.asarray(p.pos) - vp, 0.5, samples):
            lines.append(" ".join(f"{x:.9g}" for x in (*vp, *d)))
    return [p.name for p in plist], "\n".join(lines) + "\n"


def trace(octree: Path, opts: list[str], ray_text: str, names: list[str], samples: int,
          env: dict[str, str]) -> dict[str, float]:
    """Mean luminance (cd/m²) per point, one rtrace process for all rays."""
    inp = OUT / "rays.txt"
    inp.write_text(ray_text)
    with open(inp) as fin:
        p = subprocess.Popen(["rtrace", "-h", "-ov", "-faa", *opts, str(octree)], stdin=fin,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                             cwd=OUT)
        out, err = p.communicate()
    if p.returncode != 0:
        raise RuntimeError(f"rtrace {' '.join(opts)} failed: {err.decode()[-500:]}")
    vals = np.array([[float(t) for t in ln.split()] for ln in out.decode().splitlines()
                     if ln.strip()])
    lum = hdrio.luminance(vals)
    return {n: float(lum[i * samples:(i + 1) * samples].mean())
            for i, n in enumerate(names)}


def timed(octree, opts, ray_text, names, samples, env) -> tuple[dict[str, float], float]:
    """trace() and rtrace's CPU seconds (user + sys: the children's rusage difference)."""
    r0 = common.rusage_children()
    t0 = time.perf_counter()
    lum = trace(octree, opts, ray_text, names, samples, env)
    r1 = common.rusage_children()
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    print(f"    {time.perf_counter() - t0:7.1f} s wall, {cpu:7.1f} s CPU: {' '.join(opts)}",
          flush=True)
    return lum, cpu


def argv(opts: dict) -> list[str]:
    """rtrace arguments of an option dict, -u- first (correlated sampling: repeatable)."""
    out = ["-u-"]
    for k, v in opts.items():
        if v is not None:
            out += [f"-{k}", *str(v).split()]
    return out


def make_plan(env, sc, lum, user) -> dict:
    """The office's plan with the paper's set as base values and `user` pinned."""
    return pl.build_plan(pl.PlanScene(sc["files"], SCENE, sc["viewpoint"], extra=[lum]),
                         pl.PlanConfig(base=PAPER, user=user or {}), env)


def main(args: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1, help="rays per point (0.5° spot)")
    ap.add_argument("--skip-paper", action="store_true", help="only part 2")
    ns = ap.parse_args(args if args is not None else [])
    env = radenv.radiance_env()
    env["RAYPATH"] = os.pathsep.join([env["RAYPATH"], str(SCENE), str(OUT)])
    octree, lum, sc = build(env)
    names, ray_text = rays(sc, ns.samples)
    auto = make_plan(env, sc, lum, {"u": False})
    print(pl.table(auto["options"]))
    rho = auto["analysis"]["enclosure"]["rho_diffuse"]
    lines = []

    if not ns.skip_paper:
        print(f"  1. paper quality, {len(names)} points x {ns.samples} ray(s)")
        pinned = make_plan(env, sc, lum, {"u": False, "ab": PAPER["ab"]})
        (OUT / "plan_pinned.json").write_text(json.dumps(pinned, indent=2))
        ref, t_ref = timed(octree, argv(PAPER), ray_text, names, ns.samples, env)
        got, t_got = timed(octree, pl.plan_options(OUT / "plan_pinned.json"), ray_text,
                           names, ns.samples, env)
        rel = {n: got[n] / ref[n] - 1 for n in names}
        lines.append("paper set vs plan (-ab 3 pinned), paper quality: " + ", ".join(
            f"{n} {ref[n]:.4g}/{got[n]:.4g} ({100 * rel[n]:+.2f}%)" for n in names))
        lines.append(f"  max |difference| {100 * max(map(abs, rel.values())):.3f}%, CPU "
                     f"{t_ref:.1f} s -> {t_got:.1f} s (saved {t_ref - t_got:+.1f} s, "
                     f"{100 * (1 - t_got / t_ref):+.1f}%)")

    print(f"  2. bounce rule, reduced ambient quality {' '.join(argv(REDUCED))}")
    base2 = {**PAPER, **REDUCED}
    res = {}
    for label, ab in (("paper -ab 3", 3), (f"plan -ab {auto['options']['ab']['value']}",
                                          auto["options"]["ab"]["value"]),
                      ("reference -ab 16", 16)):
        o = {**base2, "ab": ab, "lr": ab, "dr": 0, "dp": None, "ss": 0, "st": 1,
             "lw": 1e-4 if ab == 16 else base2["lw"]}
        res[label] = timed(octree, argv(o), ray_text, names, ns.samples, env)
    ref16 = res["reference -ab 16"][0]
    for label, (l, cpu) in res.items():
        ab = int(label.rsplit(" ", 1)[1])
        frac = np.mean([l[n] / ref16[n] for n in names])
        lines.append(f"{label}: {frac:.3f} of the -ab 16 luminance (energy balance "
                     f"1-rho^(n+1) = {1 - rho ** (ab + 1):.3f}, relative to -ab 16 "
                     f"{(1 - rho ** (ab + 1)) / (1 - rho ** 17):.3f}), CPU {cpu:.1f} s; "
                     + ", ".join(f"{n} {l[n]:.4g}" for n in names))
    print("\n".join(lines))
    (OUT / "bench_plan.txt").write_text(common.machine() + "\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
