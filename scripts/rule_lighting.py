"""Rule script: one lighting setting traced at the reference points and a coarse grid of
directions, with a fresh ambient cache (radpano/lighting.py: the settings, the rays).

input: oct, points, plan (optional: without it params.base are the options); params:
spec, viewpoint, samples, grid; output: the setting's JSON (its photon map, if any,
built beside it as .gpm and removed); log: options, point luminances, CPU seconds.
"""

import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import lighting, policy  # noqa: E402
from radpano import points as pts  # noqa: E402
from radpano.plan import plan_options  # noqa: E402


def run(sm) -> None:
    if "plan" in sm.input.keys():
        plan_doc = json.loads(Path(sm.input.plan).read_text())
        base = plan_options(sm.input.plan, policy.PMAP_TOKEN)
    else:
        plan_doc, base = {}, list(sm.params.base)
    doc = lighting.run_setting(sm.input.oct, sm.params.viewpoint,
                               pts.load_points(Path(sm.input.points)), sm.params.samples,
                               sm.params.grid, base, plan_doc, dict(sm.params.spec),
                               str(Path(sm.output[0]).with_suffix(".gpm")), dict(os.environ))
    Path(sm.output[0]).write_text(json.dumps(doc, indent=1) + "\n")
    with open(sm.log[0], "w") as log:
        print(" ".join(doc["options"]), json.dumps(doc["points"]),
              f"rtrace {doc['rtrace_cpu_s']:.2f} s CPU, mkpmap {doc['mkpmap_cpu_s']:.2f} s",
              file=log)


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
