"""Rule script: the scene's simulation plan (plan.json and its table in the log).

input: lum (the nominal luminaires, planned after the scene's files), oct (the nominal
octree, for the region the viewpoint sees), sky (config sky's file, if any); params: files, scene_dir, viewpoint, model
(Scene.plan_model), plan (config plan), rtrace (config rtrace), conserved (the suns and
small lamps the renders hide and the stages add: plan.json "conserved"); output: plan.json;
log: the table.
"""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano.plan import PlanConfig, PlanScene, build_plan, write_plan  # noqa: E402
from radpano.radscene import PlanError  # noqa: E402


def main(sm) -> None:
    p = sm.params
    scene = PlanScene(files=p.files, dir=p.scene_dir, viewpoint=tuple(p.viewpoint),
                      extra=[sm.input.lum], model=dict(p.model), octree=sm.input.oct,
                      sky=getattr(sm.input, "sky", None))
    with open(sm.log[0], "w") as log:
        try:
            plan = build_plan(scene, PlanConfig.from_config(p.plan, p.rtrace),
                              dict(os.environ))
        except PlanError as exc:
            print(f"plan: {exc}", file=log)
            sys.exit(f"plan: {exc}")
        plan["conserved"] = dict(p.conserved)
        if p.conserved["lamps"]:
            print(f"{len(p.conserved['lamps'])} lamp(s) of at most "
                  f"{p.conserved['max_pixels']:g} pixel(s) conserved (rules/suns.smk): "
                  + ", ".join(x["surface"] for x in p.conserved["lamps"][:10])
                  + (" ..." if len(p.conserved["lamps"]) > 10 else ""), file=log)
        write_plan(plan, sm.output[0], log)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
