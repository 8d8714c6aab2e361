"""Interreflection methods against the integrating sphere's closed form: error and CPU.

The sphere (scenes/hard/integrating_sphere) traced from its centre in 300 directions
spread evenly (those within 5° of the lamp dropped), each method with rtrace's CPU
(getrusage of the children) and mkpmap's where it builds a photon map; the error of each
direction against radpano/sphere.py's closed form. The rest of the options are the
default config's plan.base (-aa .15 -ar 256 -ad 1024 -as 512). The rows: the old plan
(-ab 3 -lr 3), deep -ab with the paper's -lw .005 (which prunes the deep levels) and with
the plan's -lw, the plan's photon map (the default photons per m², bandwidth 50), and
path tracing (-aa 0: no ambient cache). One run each.

    .venv/bin/python bench/run.py lighting
"""
from __future__ import annotations

import math
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))                 # radpano
from radpano import hdrio  # noqa: E402
from radpano import policy  # noqa: E402
from radpano import pmap  # noqa: E402
from radpano import radenv  # noqa: E402
from radpano import sphere  # noqa: E402

SCENE = ROOT / "scenes/hard/integrating_sphere"


def rays(sph: sphere.Sphere, n: int = 300) -> np.ndarray:
    d = sphere.fibonacci_directions(n)
    lamp = np.asarray(sph.lamp) / np.linalg.norm(sph.lamp)
    return d[d @ lamp < math.cos(math.radians(5))]


def cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def trace(octree: Path, d: np.ndarray, opts: list[str], env) -> tuple[np.ndarray, float]:
    text = "".join(f"0 0 0 {x} {y} {z}\n" for x, y, z in d)
    t0 = cpu()
    p = subprocess.run(["rtrace", "-h", "-ov", "-faa", *opts, str(octree)], input=text,
                       env=env, capture_output=True, text=True, check=True)
    return hdrio.luminance(np.array(p.stdout.split(), dtype=float).reshape(-1, 3)), cpu() - t0


def main() -> None:
    env = radenv.radiance_env()
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())["plan"]
    base = {k: v for k, v in cfg["base"].items() if k in ("aa", "ar", "ad", "as")}
    common = ["-u-", "-ds", "0", *(t for k, v in base.items() for t in (f"-{k}", str(v)))]
    sph = sphere.from_scene(SCENE)
    d = rays(sph)
    want = sph.ray_luminance(np.zeros_like(d), d)
    photons = policy.photon_count(4 * math.pi * sph.radius ** 2, cfg["photon_map"])
    bw = int(cfg["photon_map"]["bandwidth"])
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        sc = yaml.safe_load((SCENE / "scene.yaml").read_text())
        with open(t / "s.oct", "wb") as f:
            subprocess.run(["oconv", "-f", *sc["files"]], cwd=SCENE, env=env, check=True,
                           stdout=f)
        built = pmap.build(t / "s.gpm", t / "s.oct", photons, env,
                           float(cfg["photon_map"]["predistribution"]))
        mk = built["user_s"] + built["sys_s"]
        methods = [
            ("old plan: -ab 3 -lr 3 -lw .005", ["-ab", "3", "-lr", "3", "-lw", ".005"], 0.0),
            ("-ab 20 -lr 20 -lw .005", ["-ab", "20", "-lr", "20", "-lw", ".005"], 0.0),
            (f"-ab 20 -lr 20 -lw {policy.lw_for(20):.3g} (the plan's)",
             ["-ab", "20", "-lr", "20", "-lw", f"{policy.lw_for(20):.3g}"], 0.0),
            (f"photon map {photons} photons, -ab 1 -ap {bw}",
             ["-ab", "1", "-lr", "1", "-lw", ".005", "-ap", str(t / "s.gpm"), str(bw)], mk),
            ("path tracing -ab 40 -aa 0 -ad 4096",
             ["-ab", "40", "-lr", "40", "-lw", "1e-14", "-aa", "0", "-ad", "4096", "-as",
              "0"], 0.0),
        ]
        print(f"{'method':<48} {'mean err':>9} {'rms':>7} {'max':>7} {'CPU s':>8}")
        for name, opts, extra in methods:
            got, sec = trace(t / "s.oct", d, [*common, *opts], env)
            rel = got / want - 1
            print(f"{name:<48} {100 * rel.mean():+8.2f}% {100 * math.sqrt((rel ** 2).mean()):6.2f}%"
                  f" {100 * np.abs(rel).max():6.2f}% {sec + extra:8.1f}"
                  + (f"  (mkpmap {extra:.1f})" if extra else ""))


if __name__ == "__main__":
    main()
