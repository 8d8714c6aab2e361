"""Rule script: stage V for one stage picture — point luminances, RMSE, checked."""

import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import points as pts  # noqa: E402
from radpano import validation  # noqa: E402


def run(sm) -> None:
    env = dict(os.environ)
    plist = pts.load_points(Path(sm.input.points))
    measured = {p.name: p.measured for p in plist}
    v = sm.params.view
    image = pts.image_luminance(Path(sm.input.picture), plist, sm.params.viewpoint, v["ipd"],
                                v["ex"], v["ez"], env, eye="left",
                                azimuth_deg=float(sm.params.azimuth))
    traced = json.loads(Path(sm.input.traced).read_text())
    summary = validation.write_table(Path(sm.output.csv), Path(sm.output.json), sm.params.stage,
                                     measured, image, traced, sm.params.max_rmse,
                                     sm.params.max_relative)
    if "relative_rms" in summary:
        msg = (f"stage {sm.params.stage}: {len(measured)} point(s), relative RMS "
               f"{summary['relative_rms']:.1%} against direct traces; threshold "
               f"{summary['max_relative']:g}" + ("" if summary["rmse"] is None else
                                                 f"; RMSE {summary['rmse']:.2f} cd/m2 (measured)"))
    else:
        msg = (f"stage {sm.params.stage}: RMSE {summary['rmse']:.2f} cd/m2 (picture), "
               f"{summary['rmse_traced']:.2f} (traced); threshold {sm.params.max_rmse}")
    with open(sm.log[0], "w") as log:
        print(Path(sm.output.csv).read_text() + msg, file=log)
    print(msg, file=sys.stderr)
    validation.check(summary)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
