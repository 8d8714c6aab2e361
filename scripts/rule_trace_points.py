"""Rule script: each reference point's luminance traced from the viewpoint (1° spot)."""
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import points as pts  # noqa: E402
from radpano import rulerun  # noqa: E402

def main(sm) -> None:
    plist = pts.load_points(Path(sm.input.points))
    traced = pts.trace_luminance(Path(sm.input.oct), sm.params.viewpoint, plist,
                                 sm.params.rtrace, dict(os.environ), spot_deg=0.5,
                                 samples=sm.params.samples)
    Path(sm.output[0]).write_text(json.dumps(traced, indent=2) + "\n")
    with open(sm.log[0], "w") as log:
        print(json.dumps(traced), file=log)


if "snakemake" in globals():
    rulerun.run(lambda: main(snakemake), "reference points")  # noqa: F821
