"""The small lamps' samples and additions at the headset's size (docs/BENCHMARKS.md "Small
lamps conserved"): hard/small_lamps' four lamps from a finished run's octrees, traced as
rules/suns.smk traces them for a 5760-wide panorama (16 samples a cell of E's 17 280-wide
render), and stages A's and E's additions (E through gaussfilt on a strip): the time of
each step, the flux against the samples', the peak memory.

    python bench/bench_lamps.py RESULTS_DIR    # results/hard/small_lamps of any run
"""
import math
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import yaml  # noqa: E402

from radpano import lamps, poles, radenv, sunsplat  # noqa: E402
from radpano.plan import plan_options  # noqa: E402
from radpano.radscene import expand, parse  # noqa: E402

run = sys.argv[1]
env = radenv.radiance_env("pyradiance")
cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())

opts = sunsplat.trace_options(plan_options(f"{run}/plan.json", "-"))
prims = parse(expand(["materials.rad", "room.rad", "lamps.rad"],
                     ROOT / "scenes/hard/small_lamps", env))
W = 5760
L = lamps.find_small(prims, (1, 2, 1.5), math.radians(1))   # the four lamps, whatever W
t = time.time()
doc = sunsplat.trace_samples([], f"{run}/scene/nominal_visible.oct", f"{run}/scene/nominal.oct",
                             (1, 2, 1.5), cfg["view"]["ipd"], 0.0, 0.0, 0.0,
                             poles.pole_range(cfg["view"]), opts, env, 1024, W * 3, L)
n = sum(len(x["eyes"]["left"]["directions"]) for x in doc["lamps"])
print(f"samples at finest {W * 3}: {n} an eye, {time.time() - t:.1f} s")
gauss = f"{ROOT}/build/bin/gaussfilt -stack 2 -wrap -x /3 -y /3 -r 0.55"
for stage, factor, filt in (("A", 1, None), ("E", 3, gauss)):
    t = time.time()
    adds = sunsplat.stage_additions(doc, W, W, 0.0, factor, filt,
                                    4 * 0.55 + 1 if filt else 0.0, env)
    got, want = sunsplat.flux(adds, W, W), sunsplat.samples_flux(doc)
    print(f"{stage}: {len(adds)} pixels, flux per eye (G) {got[:, 1].round(6).tolist()} "
          f"of the samples' {want[:, 1].round(6).tolist()}, {time.time() - t:.1f} s")
print(f"peak memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
