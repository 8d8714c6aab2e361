"""Rule script: reference points for a scene that has none — directions round the
viewpoint where the scene is flat, at the distance their rays hit (radpano/points.py
sample_points); nothing measured, so stage V checks each stage against the luminance
traced over its footprint.

input: oct, plan; params: viewpoint, rtrace, grid, flat, size, azimuth, stages; output:
sample_points.csv; log: the directions kept and left out.
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import numpy as np  # noqa: E402

from radpano import footprint as fpm  # noqa: E402
from radpano import points as pts  # noqa: E402
from radpano import rulerun  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    p = sm.params
    # the widest footprint of any stage: 95 % of its samples lie within this radius
    reach = max(float(np.percentile(np.hypot(*fp.offsets.T), 95)) for fp in
                (fpm.stage_footprint(s, int(f), r, float(j), 256, 1, bool(o))
                 for s, (f, r, j, o) in p.stages.items()))
    plist, skipped = rulerun.run(lambda: pts.sample_points(
        Path(sm.input.oct), tuple(p.viewpoint), list(p.rtrace), dict(os.environ),
        tuple(p.grid), float(p.flat), tuple(p.size), float(p.azimuth),
        spot_px=max(reach, 0.5)), "sample points")
    with open(sm.log[0], "w") as log:
        print(f"{len(plist)} sample point(s) kept of {p.grid[0] * p.grid[1]}, flat over "
              f"{reach:.2f} pixels round them", file=log)
        print("\n".join(skipped), file=log)
    if not plist:
        sys.exit(f"sample_points: no direction from the viewpoint {p.viewpoint} sees a flat, "
                 f"lit surface ({len(skipped)} tried; see {sm.log[0]})")
    pts.write_points(Path(sm.output[0]), plist)
