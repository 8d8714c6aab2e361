"""Rule script: the suns' and small lamps' samples (radpano/sunsplat.py trace_samples).

input: plan (its analysis names the suns: direction, angle, material), visible (the
nominal octree, suns and lamps in view), hidden (the same with them hidden); params:
materials (the suns hidden), lamps (radpano.lamps.Lamp's dicts), viewpoint, view
(ipd, ex, ez, pole merge), azimuth, samples (the least), finest (the finest render's
width), rtrace (the plan's options); output: the
samples (JSON); log: each sun's and eye's flux.
"""
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import hdrio, lamps, poles, sunsplat  # noqa: E402


def main(sm) -> None:
    p = sm.params
    plan = json.loads(Path(sm.input.plan).read_text())
    # the suns the octrees hide (rules/common.smk SUNS), no other distant source
    suns = [s for s in plan["analysis"]["sources"] if s.get("distant") and s.get("direction")
            and s["material"] in set(p.materials)]
    try:
        doc = sunsplat.trace_samples(suns, sm.input.visible, sm.input.hidden, p.viewpoint,
                                     float(p.view["ipd"]), float(p.view["ex"]),
                                     float(p.view["ez"]), float(p.azimuth),
                                     poles.pole_range(p.view),
                                     sunsplat.trace_options(list(p.rtrace)),
                                     dict(os.environ), int(p.samples), int(p.finest),
                                     [lamps.Lamp.from_dict(x) for x in p.lamps])
    except sunsplat.SunSplatError as exc:
        sys.exit(f"suns: {exc}")
    tmp = Path(sm.output[0] + ".tmp")
    tmp.write_text(json.dumps(doc) + "\n")
    os.replace(tmp, sm.output[0])
    with open(sm.log[0], "w") as log:
        for s in doc["suns"]:
            print(f"sun {s['surface']} ({s['angle_deg']:.3g} deg, {s['samples']} samples)",
                  file=log)
        for s in doc["lamps"]:
            print(f"lamp {s['surface']} of {s['material']} at {s['centre']} "
                  f"({len(s['eyes']['left']['directions'])} samples an eye)", file=log)
        f = sunsplat.samples_flux(doc)
        for eye, v in zip(("left", "right"), f):
            print(f"  {eye} eye: the suns and lamps minus what they hide, x solid angle: "
                  f"{float(hdrio.luminance(v)):.6g} lx", file=log)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
