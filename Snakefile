# radpano — the workflow. This file only sets up, includes rules/*.smk and defines targets.
#   snakemake --cores 2 all                          default config (small, minutes)
#   snakemake --cores 2 all --configfile config/paper.yaml   the paper's size and quality
#   snakemake --cores 2 headset                      the study picture at the device's size
import json
import os
import shlex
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
from radpano import cliconfig  # noqa: E402
from radpano import poles  # noqa: E402

# After a crash the same command resumes: a lock left by a run that is gone is removed, a
# live run's never (one line either way; radpano/snakemake_lock.py). While the Snakefile is
# read, because Snakemake stops on a held lock before any `onstart`; the onstart below notes
# the lock's owner (host, pid) for the next run to check. Not in jobs (they take no lock).
if workflow.is_main_process and config.get("run", {}).get("folder") is None:
    _lock_kept, _lock_msg = snakemake_lock.clear_stale_lock(Path.cwd())
    if _lock_msg:
        print(_lock_msg, file=sys.stderr)


onstart:
    snakemake_lock.record_owner(Path.cwd())


configfile: str(BASE / "config" / "config.yaml")
# `--config view='{forward: 90}'` gives "90" as a string (Snakemake's YAML base loader):
# typed as the schema asks before the schema checks it (radpano/cliconfig.py)
config.update(cliconfig.coerce(dict(config), json.loads(
    (BASE / "config" / "schema.json").read_text())))
try:
    validate(config, str(BASE / "config" / "schema.json"))
except WorkflowError:
    # one line naming the key and the problem, instead of the whole schema dump
    raise WorkflowError(wc.config_error(config, BASE / "config" / "schema.json"))

# Every rule's environment: the pictures' dates (CAPDATE=, GMT=; hdrstack) are
# SOURCE_DATE_EPOCH's, by default the project's last commit time, so two clean runs give
# the same bytes wherever they run (the run's own time and place are provenance.json's);
# this Python's bin/ on PATH; Radiance's bin/ on PATH, cal/ + lib/ on RAYPATH. Fail now if
# Radiance is not there.
try:
    os.environ.update(radenv.workflow_env(os.environ, BASE, Path(sys.executable).parent,
                                          config["radiance"]))
    RADIANCE_VERSION = radenv.check_radiance(os.environ)
except radenv.RadianceNotFound as exc:
    raise WorkflowError(str(exc))

# The scene: a bundled name (scenes/<name>/), or a path from the working directory to a
# folder with a scene.yaml, a scene.yaml, or a Radiance .rif (radpano/rif.py); every file
# it names is checked. Its results go to results/<its name>/ (a .rif's: its file name's stem).
SCENE = config["scene"]
try:
    SC = wc.load_scene(SCENE, BASE, Path.cwd(), config["view"].get("name"))
    # where the panorama's centre column looks: config view.forward, else the scene's own
    # (a .rif view's -vd), else +X
    FORWARD = wc.parse_forward(config["view"].get("forward"), "config view.forward") \
        or SC["forward"]
except wc.SceneError as exc:
    raise WorkflowError(str(exc))
AZIMUTH = wc.forward_azimuth(FORWARD)    # degrees from +X; 0 = today's +X
# the eyes' separation faded toward zenith and nadir (view.pole_merge: radpano/poles.py)
try:
    POLE = poles.pole_range(config["view"])
except ValueError as exc:
    raise WorkflowError(str(exc))
MODEL = wc.plan_model(SC)                # what a .rif gives the plan ({} for a scene.yaml)
# the scene's own folder is on RAYPATH too (its cal files, data files)
os.environ.update(radenv.with_scene_dir(os.environ, SC["dir"]))
# config run.folder: a run of its own beside the default one (the headset target's)
RUN_FOLDER = config["run"]["folder"]
RES = f"results/{SC['name']}" + (f"/{RUN_FOLDER}" if RUN_FOLDER else "")
TOOLS = str(BASE / "build" / "bin")
DEVICE = config["device"]
try:
    DEV = wc.load_device(DEVICE, BASE)
except wc.DeviceError as exc:
    raise WorkflowError(str(exc))
W, H = wc.output_size(config["output"], DEV)   # the panorama: over-under, left eye on top
if H % 2:
    raise WorkflowError(f"output: height {H} must be even (two eyes stacked)")

# The rule files, one concern each, in the order the data flows. rules/common.smk comes
# first: it defines every name more than one file uses (the stage and render tables, the
# factor lists, the command-line helpers); the others only define rules.
include: "rules/common.smk"      # (no rules) PLAN, STAGES, RENDERS, SWEEP_*, ERROR_PARAMS, helpers
include: "rules/scene.smk"       # luminaires (nominal, calibrated), octrees, the flux calibration
include: "rules/plan.smk"        # plan.json: the rtrace options the scene calls for
include: "rules/pmap.smk"        # the photon maps (pmap/nominal.gpm, pmap/calibrated.gpm)
include: "rules/render.smk"      # overture.amb, every render_<name>.hdr in tiles; stages A, B
include: "rules/filter.smk"      # stages C, D, E (gaussfilt or pfilt)
include: "rules/adaptive.smk"    # stage F: F/<variant>/pass<k>.list/.smp, F.hdr
include: "rules/tonemap.smk"     # stage T (E_<device>.tif) and its PNG, E.exr
include: "rules/validate.smk"    # stage V: validation_<stage>.csv, validation.csv
include: "rules/provenance.smk"  # provenance.json
include: "rules/sweep.smk"       # sweep/x<N>_<jit|pc>_r<R>.hdr, sweep/sweep.csv
include: "rules/accuracy.smk"    # reference.hdr, accuracy.csv/.png, figure8.png
include: "rules/lighting.smk"    # lighting/<setting>.json, lighting.csv/.png, lighting_noise.json
include: "rules/report.smk"      # the report's previews and tables (preview/, report/)
include: "rules/viewer.smk"      # viewer/: the WebXR headset page, its libraries, T.png, A–E.hdr

# cheap bookkeeping runs where snakemake runs, never as a cluster job
localrules: all, study, stage_unfiltered, validation_summary, provenance, export_png, export_exr,
    viewer_page, viewer, stage_adaptive, adaptive_samples


# ---------------------------------------------------------------- targets
rule all:
    # every stage, its validation, stage T and its exports, provenance, the headset viewer
    input:
        expand(f"{RES}/{{stage}}.hdr", stage=STAGES),
        expand(f"{RES}/validation_{{stage}}.csv", stage=STAGES),
        f"{RES}/validation.csv",
        f"{RES}/{FINAL}_{DEVICE}.tif",
        f"{RES}/{FINAL}_{DEVICE}.png",
        f"{RES}/{FINAL}.exr",
        f"{RES}/provenance.json",
        VIEWER_DIR,
    default_target: RUN_FOLDER is None    # not the headset run's `all` (below)


# What a study shows in the headset, at this run's size: the final stage, its validation,
# stage T of it and its exports, provenance, the viewer (A-E only where the final stage
# needs them). The headset target below is this at the device's size.
rule study:
    input:
        f"{RES}/{FINAL}.hdr",
        f"{RES}/validation_{FINAL}.csv",
        f"{RES}/{FINAL}_{DEVICE}.tif",
        f"{RES}/{FINAL}_{DEVICE}.png",
        f"{RES}/{FINAL}.exr",
        f"{RES}/provenance.json",
        VIEWER_DIR,


# The headset viewer alone (part of `all`): serve it with bin/serve (make view)
rule viewer:
    input:
        VIEWER_DIR,


# The studies (none is part of `all`):
#   snakemake --cores 2 sweep accuracy lighting   then   snakemake report_inputs --report results/report.html
#   (README, "What accuracy costs in time")
rule sweep:
    input:
        f"{RES}/sweep/sweep.csv",


rule accuracy:
    input:
        f"{RES}/accuracy.csv",
        f"{RES}/accuracy.png",
        f"{RES}/figure8.png",
        f"{RES}/lighting_noise.json",


rule lighting:
    input:
        f"{RES}/lighting.csv",
        f"{RES}/lighting.png",


rule report_inputs:
    input:
        rules.sweep.input,
        rules.accuracy.input,
        rules.lighting.input,
        expand(f"{RES}/preview/{{stage}}.png", stage=[*STAGES, "reference"]),
        f"{RES}/report/validation.csv",
        f"{RES}/report/timings.csv",


# ---------------------------------------------------------------- the headset target
# `snakemake --cores 2 headset`: rule study in a run of its own at the device's full size
# (config headset: its stage, size, tiles and folder, results/<scene>/headset/). That run
# is this workflow again as a Snakemake module with workflow_config.headset_config's
# config, its rules named headset_<rule>; its outputs share nothing with the default run's
# (a size of their own), so the two never overwrite each other.
if RUN_FOLDER is None:
    module headset_run:
        snakefile: str(BASE / "Snakefile")
        config: wc.headset_config(config)

    use rule * from headset_run as headset_*

    localrules: headset

    rule headset:
        input:
            rules.headset_study.input,
