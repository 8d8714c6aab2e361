"""Rule script: reference points for a scene that has none — directions round the
viewpoint where the scene is flat, at the distance their rays hit (radpano/points.py
sample_points); nothing measured, so stage V checks the stages against direct traces.

input: oct, plan; params: viewpoint, rtrace, grid, flat, size, azimuth; output:
sample_points.csv; log: the directions kept and left out.
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import points as pts  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    p = sm.params
    plist, skipped = pts.sample_points(Path(sm.input.oct), tuple(p.viewpoint), list(p.rtrace),
                                       dict(os.environ), tuple(p.grid), float(p.flat),
                                       tuple(p.size), float(p.azimuth))
    with open(sm.log[0], "w") as log:
        print(f"{len(plist)} sample point(s) kept of {p.grid[0] * p.grid[1]}", file=log)
        print("\n".join(skipped), file=log)
    if not plist:
        sys.exit(f"sample_points: no direction from the viewpoint {p.viewpoint} sees a flat, "
                 f"lit surface ({len(skipped)} tried; see {sm.log[0]})")
    pts.write_points(Path(sm.output[0]), plist)
