"""Rule script: what each pixel of a stage adds of the suns (radpano/sunsplat.py
stage_additions), as pixadd's list.

input: the samples; params: size, azimuth, factor, filter (None for A and B), reach;
output: the list; log: its pixels and flux against the samples'.
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import hdrio, sunsplat  # noqa: E402


def main(sm) -> None:
    p = sm.params
    w, h = p.size
    samples = sunsplat.read_samples(sm.input[0])
    try:
        adds = sunsplat.stage_additions(samples, int(w), int(h), float(p.azimuth),
                                        int(p.factor), p.filter, float(p.reach),
                                        dict(os.environ))
    except sunsplat.SunSplatError as exc:
        sys.exit(f"suns: {exc}")
    got, want = sunsplat.flux(adds, int(w), int(h)), sunsplat.samples_flux(samples)
    sunsplat.write_additions(sm.output[0], adds, f"suns and small lamps: {len(adds)} pixel(s)")
    with open(sm.log[0], "w") as log:
        print(f"{len(adds)} pixel(s) of {w} x {h}; flux per eye (lx): "
              + ", ".join(f"{float(hdrio.luminance(g)):.6g} of "
                          f"{float(hdrio.luminance(t)):.6g}"
                          for g, t in zip(got, want)), file=log)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
