# radpano — the workflow. This file only sets up, includes rules/*.smk and defines targets.
#   snakemake --cores 2 all                          default config (small, minutes)
#   snakemake --cores 2 --configfile config/paper.yaml all   the paper's size and quality
import os
import sys
from pathlib import Path

from snakemake.utils import min_version, validate

min_version("9.0")

sys.path.insert(0, str(Path(workflow.basedir) / "scripts"))
import radenv  # noqa: E402
import workflow_config as wc  # noqa: E402

configfile: "config/config.yaml"
validate(config, "config/schema.json")

# Radiance for every rule: bin/ on PATH, cal/ + lib/ on RAYPATH; fail now if it is not there.
try:
    os.environ.update(radenv.radiance_env(config["radiance"]))
    RADIANCE_VERSION = radenv.check_radiance(os.environ)
except radenv.RadianceNotFound as exc:
    raise WorkflowError(str(exc))

SCENE = config["scene"]
SC = wc.load_scene(SCENE)          # scenes/<scene>/scene.yaml, checked
RES = f"results/{SCENE}"
TOOLS = str(Path(workflow.basedir) / "build" / "bin")

include: "rules/scene.smk"
include: "rules/render.smk"
include: "rules/validate.smk"


rule all:
    input:
        f"{RES}/A.hdr",
        f"{RES}/validation_A.csv",
    default_target: True
