"""The criterion step: stage F's criterion options, without re-rendering: rays per pixel
and error of each.

Needs the runs step's run at the size (bench/out/adaptive_<size>/, ADAPTIVE_SIZES's first
size, default 128). Traces every one of D's rays once, in D's row tiles from the
overture's ambient file, with rtrace -ovLNm (eqrays -list of the whole grid: the very rays
and order of D's tiles, so the colours are D's render's, bit for bit); then for each
criterion below replays stage F's passes (aamark -first, then aamark on the passes so far,
max_passes times) taking each pass's samples from that set, reconstructs with aasplat and
measures against the reference as the runs step does. What this leaves out: the ambient
cache's growth in F's own passes (a real F run's samples differ from D's by that noise)
and its CPU; the rays per pixel are the real ones.

    ADAPTIVE_STEPS=criterion ADAPTIVE_SIZES=128 .venv/bin/python bench/run.py adaptive
"""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import yaml

from radpano import hdrio, metrics, plan, radenv
from radpano import raycmd

from .shared import ROOT, asked_sizes, results, sample_spans

BIN = Path(os.environ.get("RADPANO_BIN", ROOT / "build" / "bin"))
CRITERIA = [
    "-t 8 -d 1 -g 4", "-t 8 -d 0 -g 4", "-t 16 -d 0 -g 4", "-t 32 -d 0 -g 4",
    "-t 8 -d 1 -nogeom", "-t 16 -d 1 -nogeom", "-t 32 -d 1 -nogeom", "-t 16 -d 0 -nogeom",
    "-t 0.05 -d 1 -e log -nogeom", "-t 8 -d 1 -g 4 -w", "-t 16 -d 0 -g 4 -w",
    "-t 16 -d 0 -g 4 -z 1e9", "-t 16 -d 0 -g 4 -n -1",
]


def full_samples(res: Path, size: int, cfg: dict, env) -> tuple[Path, Path]:
    """Every one of D's rays traced with -ovLNm in D's tiles: a list and its samples."""
    f = cfg["stages"]["D"]["factor"]
    lst, smp = res / "bench_all.list", res / "bench_all.smp"
    if smp.exists():
        return lst, smp
    n = size * f
    lst.write_text("".join(f"{r} {c}\n" for r in range(n) for c in range(n)))
    vp = yaml.safe_load((ROOT / "scenes/office/scene.yaml").read_text())["viewpoint"]
    v = cfg["view"]
    opts = " ".join(plan.plan_options(str(res / "plan.json"),
                                      str(res / "pmap" / "calibrated.gpm")))
    parts = []
    for i, (y0, y1) in enumerate(raycmd.tile_ranges(n, cfg["tiles"])):
        amb, part = res / f"bench_all_{i}.amb", res / f"bench_all_{i}.smp"
        amb.write_bytes((res / "overture.amb").read_bytes())
        rays = (f"{BIN}/eqrays -x {n} -y {n} -vp {vp[0]} {vp[1]} {vp[2]} -ipd {v['ipd']} "
                f"-ex {v['ex']} -ez {v['ez']} -rows {y0} {y1} -j {cfg['jitter']} "
                f"-seed {cfg['seed']} -list {lst} -ff")
        subprocess.run(f"{rays} | rtrace -h -fff -ovLNm {opts} -af {amb} "
                       f"{res}/scene/calibrated.oct > {part}", shell=True, check=True,
                       env=env, cwd=res.parent.parent)
        amb.unlink()
        parts.append(part)
    smp.write_bytes(b"".join(p.read_bytes() for p in parts))
    for p in parts:
        p.unlink()
    return lst, smp


def records(smp: Path) -> tuple[bytes, list[tuple[int, int]]]:
    data = smp.read_bytes()
    return data, sample_spans(smp, data)


def replay(size: int, f: int, passes: int, crit: str, data: bytes, offs, work: Path,
           seed: int) -> tuple[Path, int]:
    grid = f"-x {size} -y {size} -f {f} -stack 2 -wrap"
    files: list[str] = []
    total = 0
    lst = subprocess.run(f"{BIN}/aamark {grid} -first -seed {seed}", shell=True,
                         check=True, capture_output=True).stdout
    for k in range(passes + 1):
        if k:
            lst = subprocess.run(f"{BIN}/aamark {grid} {crit} {' '.join(files)}", shell=True,
                                 check=True, capture_output=True).stdout
        idx = [int(r) * size * f + int(c) for r, c in
               (ln.split() for ln in lst.decode().splitlines())]
        total += len(idx)
        (work / f"p{k}.list").write_bytes(lst)
        (work / f"p{k}.smp").write_bytes(b"".join(data[offs[i][0]:offs[i][1]] for i in idx))
        files += [str(work / f"p{k}.list"), str(work / f"p{k}.smp")]
    out = work / "F.hdr"
    subprocess.run(f"{BIN}/aasplat {grid} -r 0.55 {' '.join(files)} > {out}", shell=True,
                   check=True)
    return out, total


def main() -> None:
    size = asked_sizes("128")[0]
    res = results(size)
    if not (res / "reference.hdr").exists():
        raise SystemExit(f"{res}: run the runs step at {size} first")
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    env = radenv.radiance_env()
    f, passes = cfg["stages"]["D"]["factor"], cfg["stages"]["F"]["max_passes"]
    lst, smp = full_samples(res, size, cfg, env)
    data, offs = records(smp)
    ref = hdrio.read_luminance(res / "reference.hdr", env)
    edges = metrics.edge_mask(ref, 0.1)
    work = res / "bench_criterion"
    work.mkdir(exist_ok=True)
    # every subpixel present: the set reconstructs to stage E exactly
    full = subprocess.run(f"{BIN}/aasplat -x {size} -y {size} -f {f} -stack 2 -wrap -r 0.55 "
                          f"{lst} {smp} | {BIN}/rgbecat -flat | tail -c {size * size * 4}",
                          shell=True, check=True, capture_output=True).stdout
    e_px = subprocess.run(f"{BIN}/rgbecat -flat {res}/E.hdr | tail -c {size * size * 4}",
                          shell=True, check=True, capture_output=True).stdout
    print(f"{size} x {size}: every subpixel of the set through aasplat == E.hdr: "
          f"{full == e_px}")
    for crit in CRITERIA:
        out, total = replay(size, f, passes, crit, data, offs, work, cfg["seed"])
        e = metrics.image_errors(hdrio.read_luminance(out, env), ref, edges)
        print(f"  {crit:30s} rays/px {total / size ** 2:6.3f}  rel RMSE {e['rel_rmse']:.4f}  "
              f"edges {e['rel_rmse_edges']:.4f}  1-PU21-SSIM {e['pu_ssim_err']:.5f}")
