"""Rule script: how much a photon map's own noise (blotches) shows in a picture, beside the
anti-aliasing error of stage E.

Two pictures at the output size and pixel centres, each with a fresh ambient cache and the
plan's options, that differ only in the photon map: the workflow's (mkpmap's seed 0) and
one built with another seed. Their difference is the photon noise of each, twice over:
noise = sqrt(mean_w (a − b)² / 2) / mean (metrics.independent_noise), over the whole
picture and over its flat half (the reference's smallest log gradients, where blotches
show). It is compared with E's relative RMSE against the reference (the accuracy study's
metric, metrics.rel_rmse): the defaults are right when the photon noise is the smaller. A plan without a photon map has
no photon noise to measure; the JSON says so.
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import hdrio  # noqa: E402
from radpano import metrics  # noqa: E402
from radpano import pmap as pm  # noqa: E402
from radpano.plan import plan_options  # noqa: E402


def render(rays: str, fmt: str, w: int, h: int, opts: list[str], octree: str, out: Path,
           env: dict[str, str]) -> None:
    amb = out.with_suffix(".amb")
    amb.unlink(missing_ok=True)
    cmd = f"{rays} | rtrace -f{fmt}c -x {w} -y {h} {' '.join(opts)} -af {amb} {octree} > {out}"
    p = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], env=env, capture_output=True,
                       text=True)
    amb.unlink(missing_ok=True)
    if p.returncode != 0:
        raise RuntimeError(f"render for the photon noise failed ({p.returncode}): "
                           f"{p.stderr.strip()[-400:]}")


def luminance(path: Path, env: dict[str, str]):
    info = hdrio.header_info(path, env)
    return hdrio.luminance(hdrio.read_with_pvalue(path, env), info["exposure"])


def run(sm) -> None:
    env = dict(os.environ)
    doc = json.loads(Path(sm.input.plan).read_text())
    lt = doc.get("lighting", {})
    e_err = metrics.rel_rmse(luminance(Path(sm.input.e), env),
                             luminance(Path(sm.input.reference), env))
    result = {"method": lt.get("method"), "e_rel_rmse": e_err}
    if lt.get("method") != "photon_map":
        result["note"] = "the plan has no photon map: no photon noise to measure"
    else:
        w, h = sm.params.size
        ref = luminance(Path(sm.input.reference), env)
        flat = metrics.flat_mask(ref, sm.params.flat_fraction)
        with tempfile.TemporaryDirectory(dir=Path(sm.output[0]).parent) as tmp:
            t = Path(tmp)
            other = pm.build(t / "seed.gpm", sm.input.oct, int(lt["photons"]), env,
                             float(lt["predistribution"]), seed=int(sm.params.seed))
            pics = []
            for name, gpm in (("a", sm.input.pmap), ("b", t / "seed.gpm")):
                opts = plan_options(sm.input.plan, gpm)
                render(sm.params.rays, sm.params.fmt, w, h, opts, sm.input.oct,
                       t / f"{name}.hdr", env)
                pics.append(luminance(t / f"{name}.hdr", env))
        a, b = pics
        result.update({"photons": lt["photons"], "bandwidth": lt["bandwidth"],
                       "seed": int(sm.params.seed),
                       "noise_rel_rms": metrics.independent_noise(a, b),
                       "noise_rel_rms_flat": metrics.independent_noise(a, b, flat),
                       "flat_fraction": sm.params.flat_fraction,
                       "mkpmap_cpu_s": other["user_s"] + other["sys_s"]})
        result["below_e_error"] = result["noise_rel_rms"] < e_err
    Path(sm.output[0]).write_text(json.dumps(result, indent=2) + "\n")
    with open(sm.log[0], "w") as log:
        print(json.dumps(result), file=log)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
