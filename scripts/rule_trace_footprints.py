"""Rule script: the luminance traced over each stage's footprint round each reference
point's pixel (radpano/footprint.py trace_footprints), for stage V.

input: oct (calibrated), points, plan, pmap, amb (the overture's ambient file);
params: viewpoint, view, azimuth, size, rtrace, stages (stage -> [factor, radius, jitter,
one_ray]: the one stage), samples, seed; output: footprints/<stage>.json (pixels, stage
-> point -> mean, std, ...).
"""
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import footprint as fpm  # noqa: E402
from radpano import points as pts  # noqa: E402
from radpano import poles  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    p = sm.params
    w, h = p.size
    plist = pts.load_points(Path(sm.input.points))
    pixels = {q.name: pts.eye_pixel(q.pos, p.viewpoint, w, h, p.view["ipd"], p.view["ex"],
                                    p.view["ez"], "left", float(p.azimuth),
                                    poles.pole_range(p.view)) for q in plist}
    fps = [fpm.stage_footprint(stage, int(f), r, float(j), int(p.samples), int(p.seed), bool(one))
           for stage, (f, r, j, one) in p.stages.items()]
    amb = sm.input.amb if Path(sm.input.amb).stat().st_size else None
    try:
        out = fpm.trace_footprints(str(sm.input.oct), amb, pixels, fps, (w, h), p.viewpoint,
                                   p.view, float(p.azimuth), list(p.rtrace), dict(os.environ))
    except RuntimeError as exc:
        sys.exit(f"stage V footprints: {exc}")
    doc = {"pixels": {k: list(v) for k, v in pixels.items()}, "stages": out}
    Path(sm.output[0]).write_text(json.dumps(doc, indent=2) + "\n")
    with open(sm.log[0], "w") as log:
        for stage, per in out.items():
            print(stage, " ".join(f"{k}={v['mean']:.4g}±{v['std']:.2g}" for k, v in per.items()),
                  file=log)
