"""Rule script: luminance at the reference points and a coarse grid of directions, traced
from the viewpoint by one rtrace with one lighting setting and a fresh ambient cache.

A setting (rules/accuracy.smk) is a method and the rtrace options it changes:
  plan        the plan's own options (its photon map, if it has one, built here anew);
  ambient     deep -ab without a photon map: -ab N, and -lr and -lw following -ab as the
              plan sets them (-lr = N + the plan's specular chain, -lw <= 0.5^N / 10);
  photon_map  the plan's options with -ab 1 and a global photon map of `photons` photons
              gathered with `bandwidth`, built here (mkpmap's CPU counts in the cost).
Rays: each reference point over a 0.5° spot (`samples` rays, as the calibration traces
it), then `grid` = [n_az, n_alt] directions from the viewpoint (azimuths 0, 360/n_az, …;
altitudes evenly between −60° and +60°, never a pole). The CPU seconds of rtrace itself
(getrusage of the children), and of mkpmap, are written into the JSON: the rule's
benchmark samples and misses part of them.
"""

import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import hdrio, policy  # noqa: E402
from radpano import pmap as pm  # noqa: E402
from radpano import points as pts  # noqa: E402
from radpano.plan import plan_options  # noqa: E402


def parse_options(opts: list[str]) -> dict[str, list[str]]:
    """rtrace arguments as option name -> its values, in order: an option is a token "-" +
    letter; its values are the tokens up to the next option (negative numbers are values)."""
    parsed: dict[str, list[str]] = {}
    key = None
    for t in opts:
        if len(t) > 1 and t[0] == "-" and t[1].isalpha():
            key = t[1:]
            parsed[key] = []
        elif key is None:
            raise ValueError(f"rtrace options: value {t!r} before any option")
        else:
            parsed[key].append(t)
    return parsed


def override(opts: list[str], new: dict) -> list[str]:
    """rtrace arguments with some options replaced (or added): ["-ab", "2", "-u-"] with
    {"ab": 8} -> ["-ab", "8", "-u-"]. An option is a token "-" + letter; its values are
    the tokens up to the next option (negative numbers are values)."""
    parsed = parse_options(opts)
    for k, v in new.items():
        switches = [s for s in parsed if s.rstrip("+-") == k and s != k]
        for s in switches:
            del parsed[s]
        if v is None:                        # None: the option is dropped
            parsed.pop(k, None)
        elif isinstance(v, bool):
            parsed.pop(k, None)
            parsed[f"{k}{'+' if v else '-'}"] = []
        else:
            parsed[k] = str(v).split()
    return [tok for k, vals in parsed.items() for tok in (f"-{k}", *vals)]


def grid_directions(n_az: int, n_alt: int) -> np.ndarray:
    az = np.arange(n_az) * 2 * math.pi / n_az
    alt = np.radians(np.linspace(-60, 60, n_alt)) if n_alt > 1 else np.zeros(1)
    a, e = np.meshgrid(az, alt)
    return np.stack([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)], -1).reshape(-1, 3)


def trace(octree: str, viewpoint, plist, samples: int, grid, opts: list[str],
          env: dict[str, str]) -> dict:
    vp = np.asarray(viewpoint, dtype=float)
    dirs = [pts.spot_directions(np.asarray(p.pos) - vp, 0.5, samples) for p in plist]
    dirs.append(grid_directions(*grid))
    d = np.vstack(dirs)
    text = "".join(f"{vp[0]:.9g} {vp[1]:.9g} {vp[2]:.9g} {x:.9g} {y:.9g} {z:.9g}\n"
                   for x, y, z in d)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    out = subprocess.run(["rtrace", "-h", "-ov", "-faa", *opts, octree], input=text,
                         env=env, capture_output=True, text=True)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"rtrace exited {out.returncode}: {out.stderr.strip()}")
    vals = np.array(out.stdout.split(), dtype=float).reshape(-1, 3)
    if len(vals) != len(d):
        raise RuntimeError(f"rtrace returned {len(vals)} values for {len(d)} rays")
    lum = hdrio.luminance(vals)
    n = len(plist) * samples
    return {"options": opts,
            "points": {p.name: float(lum[i * samples:(i + 1) * samples].mean())
                       for i, p in enumerate(plist)},
            "grid": [float(v) for v in lum[n:]],
            "grid_shape": list(grid), "rays": int(len(d)),
            "rtrace_cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "rtrace_wall_s": wall}


def setting_options(plan_opts: list[str], plan_doc: dict, spec: dict,
                    pmap: str | None) -> tuple[list[str], dict | None]:
    """(rtrace options, photon map to build {photons, bandwidth} or None) of a setting.

    plan_opts: the plan's options with the token policy.PMAP_TOKEN for its photon map."""
    method = spec.get("method", "plan")
    lighting = plan_doc.get("lighting", {})
    if "or_ambient" in spec and lighting.get("method") != "photon_map":
        # the reference follows the plan's method: deep -ab where the plan has no photon map
        spec = {"method": "ambient", "ab": spec["or_ambient"], "set": spec.get("set", {})}
        method = "ambient"
    sets = dict(spec.get("set", {}))
    value = {k: v[0] for k, v in parse_options(plan_opts).items() if v}
    ab_plan = int(value.get("ab", 0))
    lr_plan = int(value.get("lr", ab_plan))
    lw_plan = float(value.get("lw", 0.005))
    build = None
    if method == "plan":
        # the plan's photon map, unless the setting drops -ap (the paper's options)
        if lighting.get("method") == "photon_map" and not ("ap" in sets and sets["ap"] is None):
            build = {"photons": int(lighting["photons"]),
                     "bandwidth": int(lighting["bandwidth"])}
    elif method == "ambient":
        ab = int(spec["ab"])
        chain = max(lr_plan - ab_plan, 0)
        sets = {"ab": ab, "lr": ab + chain,
                "lw": min(lw_plan, float(f"{policy.lw_for(ab):.3g}")),
                "ap": None, **sets}
    elif method == "photon_map":
        build = {"photons": int(spec["photons"]), "bandwidth": int(spec["bandwidth"])}
        chain = max(lr_plan - ab_plan, 0)
        sets = {"ab": 1, "lr": 1 + chain, **sets}
    else:
        raise ValueError(f"lighting setting: unknown method {method!r}")
    if build is not None:
        sets["ap"] = f"{pmap} {build['bandwidth']}"
    opts = override(plan_opts, sets)
    if policy.PMAP_TOKEN in opts:
        raise ValueError(f"lighting setting {spec}: the plan's photon map has no file here")
    return opts, build


def run(sm) -> None:
    plist = pts.load_points(Path(sm.input.points))
    if "plan" in sm.input.keys():
        plan_doc = json.loads(Path(sm.input.plan).read_text())
        base = plan_options(sm.input.plan, policy.PMAP_TOKEN)
    else:
        plan_doc, base = {}, list(sm.params.base)
    pmap_file = str(Path(sm.output[0]).with_suffix(".gpm"))
    opts, build = setting_options(base, plan_doc, dict(sm.params.spec), pmap_file)
    env = dict(os.environ)
    built = None
    if build is not None:
        built = pm.build(pmap_file, sm.input.oct, build["photons"], env,
                         float(plan_doc.get("lighting", {}).get("predistribution", 0.02)))
    try:
        doc = trace(sm.input.oct, sm.params.viewpoint, plist, sm.params.samples,
                    sm.params.grid, opts, env)
    finally:
        Path(pmap_file).unlink(missing_ok=True)
    doc["method"] = "photon_map" if build else (
        "ambient" if "-ap" not in opts else "plan")
    doc["photons"] = build["photons"] if build else 0
    doc["bandwidth"] = build["bandwidth"] if build else 0
    doc["mkpmap_cpu_s"] = (built["user_s"] + built["sys_s"]) if built else 0.0
    Path(sm.output[0]).write_text(json.dumps(doc, indent=1) + "\n")
    with open(sm.log[0], "w") as log:
        print(" ".join(doc["options"]), json.dumps(doc["points"]),
              f"rtrace {doc['rtrace_cpu_s']:.2f} s CPU, mkpmap {doc['mkpmap_cpu_s']:.2f} s",
              file=log)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
