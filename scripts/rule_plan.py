"""Rule script: the scene's simulation plan (plan.json and its table in the log).

input: lum (the nominal luminaires, planned after the scene's files), oct (the nominal
octree, for the region the viewpoint sees); params: files,
scene_dir, viewpoint, base, user (config rtrace), target_accuracy, max_bounces, mode,
photon_map; output: plan.json; log: the table.
"""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano.plan import build_plan, write_plan  # noqa: E402
from radpano.radscene import PlanError  # noqa: E402


def main(sm) -> None:
    p = sm.params
    with open(sm.log[0], "w") as log:
        try:
            plan = build_plan(p.files, p.scene_dir, tuple(p.viewpoint), dict(os.environ),
                              dict(p.base), dict(p.user), float(p.target_accuracy),
                              int(p.max_bounces), [sm.input.lum], p.mode,
                              dict(p.photon_map), dict(p.model), sm.input.oct)
        except PlanError as exc:
            print(f"plan: {exc}", file=log)
            sys.exit(f"plan: {exc}")
        write_plan(plan, sm.output[0], log)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
