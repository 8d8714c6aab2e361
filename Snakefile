# radpano — the workflow. This file only sets up, includes rules/*.smk and defines targets.
#   snakemake --cores 2 all                          default config (small, minutes)
#   snakemake --cores 2 all --configfile config/paper.yaml   the paper's size and quality
import os
import subprocess
import sys
from pathlib import Path

from snakemake.utils import min_version, validate

min_version("9.0")

BASE = Path(workflow.basedir)      # sources live here; results go to the working directory
sys.path.insert(0, str(BASE))       # the radpano package (radpano/)
from radpano import radenv  # noqa: E402
from radpano import workflow_config as wc  # noqa: E402
from radpano import plan as planner  # noqa: E402
from radpano import snakemake_lock  # noqa: E402

# After a crash the same command resumes: a lock left by a run that is gone is removed, a
# live run's never (one line either way; radpano/snakemake_lock.py). While the Snakefile is
# read, because Snakemake stops on a held lock before any `onstart`; the onstart below notes
# the lock's owner (host, pid) for the next run to check. Not in jobs (they take no lock).
if workflow.is_main_process:
    _lock_kept, _lock_msg = snakemake_lock.clear_stale_lock(Path.cwd())
    if _lock_msg:
        print(_lock_msg, file=sys.stderr)


onstart:
    snakemake_lock.record_owner(Path.cwd())


configfile: str(BASE / "config" / "config.yaml")
try:
    validate(config, str(BASE / "config" / "schema.json"))
except WorkflowError:
    # one line naming the key and the problem, instead of the whole schema dump
    raise WorkflowError(wc.config_error(config, BASE / "config" / "schema.json"))

# The pictures' dates (CAPDATE=, GMT=; hdrstack) are SOURCE_DATE_EPOCH's, by default the
# project's last commit time: two clean runs give the same bytes wherever they run. The run's
# own time and place are provenance.json's.
if not os.environ.get("SOURCE_DATE_EPOCH"):
    _git = subprocess.run(["git", "-C", str(BASE), "log", "-1", "--format=%ct"],
                          capture_output=True, text=True)
    os.environ["SOURCE_DATE_EPOCH"] = (_git.stdout.strip() if _git.stdout.strip().isdigit()
                                       else str(int((BASE / "Snakefile").stat().st_mtime)))
# This Python's bin/ (the venv: oiiotool, snakemake) on PATH, activated or not.
os.environ["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), os.environ["PATH"]])
# Radiance for every rule: bin/ on PATH, cal/ + lib/ on RAYPATH; fail now if it is not there.
try:
    os.environ.update(radenv.radiance_env(config["radiance"]))
    RADIANCE_VERSION = radenv.check_radiance(os.environ)
except radenv.RadianceNotFound as exc:
    raise WorkflowError(str(exc))

SCENE = config["scene"]
try:
    SC = wc.load_scene(SCENE, BASE)  # scenes/<scene>/scene.yaml, every file it names checked
except wc.SceneError as exc:
    raise WorkflowError(str(exc))
# the scene's own folder is on RAYPATH too (its cal files, data files)
os.environ["RAYPATH"] = os.pathsep.join([os.environ["RAYPATH"], SC["dir"]])
RES = f"results/{SCENE}"
TOOLS = str(BASE / "build" / "bin")
DEVICE = config["device"]
try:
    DEV = wc.load_device(DEVICE, BASE)
except wc.DeviceError as exc:
    raise WorkflowError(str(exc))
W, H = wc.output_size(config["output"], DEV)   # the panorama: over-under, left eye on top
if H % 2:
    raise WorkflowError(f"output: height {H} must be even (two eyes stacked)")

include: "rules/common.smk"
include: "rules/scene.smk"
include: "rules/plan.smk"
include: "rules/pmap.smk"
include: "rules/render.smk"
include: "rules/filter.smk"
include: "rules/tonemap.smk"
include: "rules/validate.smk"
include: "rules/report.smk"
include: "rules/sweep.smk"
include: "rules/accuracy.smk"

# cheap bookkeeping runs where snakemake runs, never as a cluster job
localrules: all, stage_unfiltered, validation_summary, provenance, export_png, export_exr


rule all:
    input:
        expand(f"{RES}/{{stage}}.hdr", stage=STAGES),
        expand(f"{RES}/validation_{{stage}}.csv", stage=STAGES),
        f"{RES}/validation.csv",
        f"{RES}/E_{DEVICE}.tif",
        f"{RES}/E_{DEVICE}.png",
        f"{RES}/E.exr",
        f"{RES}/provenance.json",
    default_target: True
