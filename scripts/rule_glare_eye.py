"""Rule script: one eye's glare by gaze direction (radpano/glare.py evaluate).

input: pano (the glare stage; without its conserved suns and lamps where it has some),
tool (eq2fish), samples (those sources' samples, suns/samples.json, when any); params:
grid ((azimuth, elevation) pairs), size (the fisheye's side), forward (the azimuth the
centre column faces), viewpoint, options (evalglare's extra options), tools; output: the
eye's rows (JSON); log: each direction's DGP and Ev.
"""
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import glare, sunsplat  # noqa: E402


def main(sm) -> None:
    p = sm.params
    eye = sm.wildcards.eye
    rows = []
    samples = (sunsplat.read_samples(sm.input.samples) if "samples" in sm.input.keys()
               else None)
    with open(sm.log[0], "w") as log:
        if samples:
            print(f"{len(samples['suns'])} sun(s), {len(samples.get('lamps', []))} small "
                  "lamp(s) added to each fisheye at its resolution", file=log)
        for az, el in p.grid:
            try:
                row = glare.evaluate(sm.input.pano, eye, az, el, float(p.forward),
                                     int(p.size), p.tools, dict(os.environ), p.viewpoint,
                                     list(p.options), samples=samples)
            except glare.GlareError as exc:
                print(f"glare: {exc}", file=log)
                sys.exit(f"glare: {exc}")
            print(f"{eye} azimuth {az:g} elevation {el:g}: DGP {row['dgp']:.3f}, "
                  f"Ev {row['ev_lx']:.4g} lx, {row['sources']} glare source(s)", file=log)
            rows.append(row)
    tmp = Path(sm.output[0] + ".tmp")
    tmp.write_text(json.dumps(rows) + "\n")
    os.replace(tmp, sm.output[0])


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
