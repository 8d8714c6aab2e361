"""Rule script: the guard rails before any render (radpano/guards.py check_scene).

input: oct (nominal), plan; params: viewpoint, zone, rtrace; output: scene_check.json
(not written when a check fails); log: the warnings and errors.
"""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import guards, rulerun  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    plan = json.loads(Path(sm.input.plan).read_text())
    r = rulerun.run(lambda: guards.check_scene(sm.input.oct, sm.params.viewpoint, plan,
                                               sm.params.zone, sm.params.rtrace),
                    "scene check")
    lines = [*(f"ERROR: {e}" for e in r["errors"]), *(f"WARNING: {w}" for w in r["warnings"])]
    Path(sm.log[0]).write_text("\n".join(lines or ["scene check: nothing to report"]) + "\n")
    for line in lines:
        print(f"scene check: {line}", file=sys.stderr)
    try:
        guards.write_checks(r, sm.output[0])
    except guards.SceneCheckFailed as exc:
        sys.exit(str(exc))
