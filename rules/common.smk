# What the rule files share, defined once and before use (the Snakefile includes this file
# first): the run's set-up (config, Radiance's environment, the scene and device: RUN), the
# plan's options, the stage table, the render table, the sweep's and the accuracy study's
# factor lists, and the helpers that turn them into command lines. No rule lives here, and
# no rule file uses a name another rule file defines.
import json
import math
import os
import shlex
import sys
from pathlib import Path

from snakemake.utils import validate

BASE = Path(workflow.basedir)      # sources live here; results go to the working directory
sys.path.insert(0, str(BASE))       # the radpano package (radpano/)
from radpano import cliconfig, lightgroups, poles, radenv, runconfig, snakemake_lock  # noqa: E402
from radpano import glare as glarelib  # noqa: E402
from radpano import lamps as lamplib  # noqa: E402
from radpano import plan as planner  # noqa: E402
from radpano import raycmd  # noqa: E402
from radpano import sky as skylib  # noqa: E402
from radpano.device import device_flags  # noqa: E402
from radpano.forward import follow_forward  # noqa: E402

# ---------------------------------------------------------------- the run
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
    raise WorkflowError(runconfig.config_error(config, BASE / "config" / "schema.json"))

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

# The run: what every rule file reads of the config, the scene and the device (RUN: a
# runconfig.Run); its scene (SCENE) and results folder (RES) by their own names.
try:
    RUN = runconfig.load_run(config, BASE, Path.cwd())
except runconfig.RunError as exc:
    raise WorkflowError(str(exc))
SCENE = RUN.scene
RES = RUN.res
# the scene's own folder is on RAYPATH too (its cal files, data files)
os.environ.update(radenv.with_scene_dir(os.environ, SCENE.dir))

# ---------------------------------------------------------------- daylight
# Config sky (radpano/sky.py; else the scene.yaml's): this run's sky (SKY; None: the
# model's own), written by rule sky (rules/scene.smk) to SKY_FILE, in place of the model's
# distant sources in the octree, the plan and the light groups. A list is a sweep: SKIES,
# the other skies, each a run of its own (the Snakefile's sky modules) in
# results/<scene>/skies/<name>/, its luminaires calibrated as this run's
# (RUN.calibration_from) and its points sampled (what was measured was measured under one
# sky).
SKY = RUN.sky
SKY_FILE = f"{RES}/scene/sky.rad" if SKY else None
try:
    SKY_TEXT = skylib.sky_text(SKY, os.environ) if SKY else None
except skylib.SkyError as exc:
    raise WorkflowError(str(exc))
SKIES = [s.name for s in RUN.skies[1:]] if RUN.sky_sweep_main else []

# ---------------------------------------------------------------- lighting scenes
# The light groups and presets (radpano/lightgroups.py; None while no preset is asked
# for). A light group's own run (config run.group, the Snakefile's group modules) renders
# that group alone: GROUP; it shares SHARED's plan, calibration, guard rails and stage F
# passes (the run it belongs to), so every group's picture has the same rays and settings.
try:
    LIGHT = lightgroups.load_lighting(config["lighting"], SCENE, os.environ,
                                      force=RUN.group is not None, sky=SKY_TEXT,
                                      lenient=RUN.calibration_from is not None)
    if LIGHT and LIGHT.skipped and workflow.is_main_process and RUN.group is None:
        for _line in LIGHT.skipped:
            if lightgroups.first_time(f"sky '{SKY.name}': {_line}"):
                print(f"sky '{SKY.name}': {_line}", file=sys.stderr)
    GROUP = LIGHT.group(RUN.group) if RUN.group else None
except lightgroups.LightingError as exc:
    raise WorkflowError(str(exc))
except StopIteration:
    raise WorkflowError(f"run.group: '{RUN.group}' is not a light group")
SHARED = RUN.parent or RES

# ---------------------------------------------------------------- suns conserved
# The scene's suns (a light `source` under 10 deg: lightgroups' kind "sun") are hidden from
# view rays in every octree the renders trace and added to each stage by their share of
# each pixel (radpano/sunsplat.py, rules/suns.smk): the stage rules then write NOSUN/ and
# rule sun_stage the stages. nominal_visible.oct keeps them in view (the guard rails, the
# suns' samples): SEEN_OCTREE.
# Small lamps likewise (radpano/lamps.py): the model's light surfaces no more than
# small_lamps.max_pixels output pixels across seen from the viewpoint (LAMPS; LAMP_KEYS
# the surfaces the octrees hide).
try:
    SUNS = (sorted({s.name for s in lightgroups.sources_of(SCENE, os.environ, SKY_TEXT,
                                                           strict=False)
                    if s.kind == "sun"}) if config["suns"]["conserve"] else [])
    LAMPS = (lamplib.find_small(lightgroups.primitives_of(SCENE, os.environ, SKY_TEXT),
                                SCENE.viewpoint, config["small_lamps"]["max_pixels"]
                                * 2 * math.pi / RUN.width)
             if config["small_lamps"]["conserve"] else [])
except lightgroups.LightingError as exc:
    raise WorkflowError(str(exc))
LAMP_KEYS = [x.key for x in LAMPS]
NOSUN = f"{RES}/nosun" if SUNS or LAMPS else RES
SEEN_OCTREE = "nominal_visible" if SUNS or LAMPS else "nominal"
# the groups' runs: results/<scene>/[<folder>/]groups/<group>/ (none in a group's own run)
GROUPS = [g.name for g in LIGHT.groups] if LIGHT and GROUP is None else []
PRESETS = list(LIGHT.presets) if GROUPS else []
# each preset's per-channel factor on each group's picture (rules/presets.smk); the presets
# whose every group is at its nominal output (the measured condition: stage V applies);
# the stages composed, and the one stage T maps and the viewer composes
PRESET_FACTORS = {p: lightgroups.factors(LIGHT.presets[p], LIGHT.groups) for p in PRESETS}
NOMINAL_PRESETS = [p for p in PRESETS if lightgroups.is_nominal(LIGHT.presets[p], LIGHT.groups)]
PRESET_STAGES = list(LIGHT.stages) if PRESETS else []
PRESET_FINAL = (config["run"]["final_stage"] if config["run"]["final_stage"] in PRESET_STAGES
                else PRESET_STAGES[-1]) if PRESETS else None

# ---------------------------------------------------------------- the plan
PLAN = f"{SHARED}/plan.json"       # rtrace options: the plan's (user pins included)
SCENE_CHECK = f"{SHARED}/scene_check.json"   # the guard rails passed

# A costly job's shell command, timed exactly: bash's `time` of the whole pipeline (user
# and system time of every process in it, which Snakemake's sampling `benchmark:` misses
# in part) into {output.cpu} as "wall_s user_s sys_s"; the pipeline's own stderr is kept.
TIMED = ("TIMEFORMAT='%R %U %S'; {{{{ time {{{{ {0}; }}}} 2>&3; }}}} 3>&2 "
         "2> {{output.cpu}}")


def timed(command, setup=""):
    """A shell directive: `setup` (not timed), then `command` timed as TIMED says."""
    return setup + TIMED.format(command)


def scene_folder(wildcards):
    """The scene's own folder: oconv and the planner read its files from there."""
    return SCENE.dir


def pmap_of(variant):
    """The photon map of an octree variant (rules/pmap.smk): an input of every rule that
    traces that octree with the plan's options (empty when the plan uses none)."""
    return f"{RES}/pmap/{variant}.gpm"


def plan_list(wildcards, input):
    """The plan's rtrace options as a list (for script rules), -ap naming input.pmap; a
    light group's with -av 0 0 0 (lightgroups.group_options: the model's constant ambient
    is a component of its own)."""
    opts = planner.plan_options(input.plan, getattr(input, "pmap", None))
    return lightgroups.group_options(opts, GROUP) if GROUP else opts


def plan_opts(wildcards, input):
    """The plan's rtrace options as one string (for shell rules), as plan_list."""
    return " ".join(plan_list(wildcards, input))


# ---------------------------------------------------------------- the stage table
# A pixel centres; B jittered; C, D, E jittered at config `stages` factor x the output
# size, reduced by a Gaussian of that stage's radius; F adaptive (a subset of D's rays,
# E's Gaussian; rules/adaptive.smk). The render each of A-E is made from:
STAGES = ["A", "B", "C", "D", "E", "F"]
# config run: the stage T tone-maps and the EXR exports (rules/tonemap.smk), and the
# linear stages the headset viewer shows (rules/viewer.smk)
FINAL = config["run"]["final_stage"]
VIEWER_STAGES = list(config["run"]["viewer_stages"])
STAGE_RENDER = {"A": "A", "B": "os1"}
STAGE_RENDER.update({s: f"os{config['stages'][s]['factor']}" for s in "CDE"})

# What each stage's pixel averages (stage V's footprints, radpano/footprint.py):
# stage -> [render factor, Gaussian radius (None: no filter), jitter, one-ray pixel]
FOOTPRINTS = {"A": [1, None, 0.0, False], "B": [1, None, float(config["jitter"]), False]}
FOOTPRINTS.update({s: [config["stages"][s]["factor"], config["stages"][s]["radius"],
                       float(config["jitter"]), False] for s in "CDE"})
FOOTPRINTS["F"] = [config["stages"]["D"]["factor"], config["stages"]["E"]["radius"],
                   float(config["jitter"]), True]

# Stage V's check of one stage picture (scripts/rule_validate.py): its parameters, for a
# rendered stage (rules/validate.smk) and a composed preset's (rules/presets.smk) alike
VALIDATE_PARAMS = {
    "stage": "{stage}",
    "viewpoint": SCENE.viewpoint,
    "view": config["view"],
    "azimuth": RUN.azimuth,
    "max_rmse": config["validation"]["max_rmse"],
    "floor": config["validation"]["footprint_floor"],
    "sigmas": config["validation"]["footprint_sigmas"],
}

# ---------------------------------------------------------------- the factor lists
SWEEP = config["sweep"]            # radii x factors x jitter (rules/sweep.smk)
ACC = config["accuracy"]           # the accuracy and lighting studies
REF_FACTOR = ACC["reference_factor"]
# the study areas (Figure 8) are given facing +X: moved to stay on the same things
STUDY_AREAS = follow_forward(ACC["study_areas"], RUN.azimuth)

# ---------------------------------------------------------------- the render table
# Which renders exist and at what factor: RENDERS[name] = (factor, jitter). "A" = pixel
# centres at the output size; "os<N>" = jittered at N x the output size (os1 for B, one per
# oversampling factor of C/D/E: E reuses D's render, and the sweep's factors and the
# reference's); "pc<N>" = pixel centres at N x (the sweep's; pc1 is A). A factor a stage
# uses shares its render. Each render is made in row tiles (rules/render.smk).
VIEW = config["view"]
VP = SCENE.viewpoint
# the reference points: the scene's points.csv, or (a scene without one) directions sampled
# round the viewpoint where the picture is flat (rules/validate.smk sample_points)
POINTS = f"{SCENE.dir}/{SCENE.points}" if SCENE.points else f"{RES}/sample_points.csv"
JITTER = float(config["jitter"])
RENDERS = {"A": (1, 0.0)}
RENDERS.update({name: (int(name[2:]), JITTER) for name in STAGE_RENDER.values() if name != "A"})
RENDERS.update({f"os{n}": (n, JITTER) for n in [*SWEEP["factors"], REF_FACTOR]})
RENDERS.update({f"pc{n}": (n, 0.0) for n in SWEEP["factors"] if n > 1})
OVERTURE_FACTOR = float(config["overture"]["factor"])
OW = max(2, round(RUN.width * OVERTURE_FACTOR))              # overture ray set: pixel centres
OH = max(2, round(RUN.height * OVERTURE_FACTOR / 2) * 2)
OVERTURE_BANDS = raycmd.overture_parts(OH, int(config["overture"]["processes"]))
OVERTURE_PARTS = len(OVERTURE_BANDS)


def render_size(name):
    factor = RENDERS[name][0]
    return RUN.width * factor, RUN.height * factor


def ray_command(w, h, y0, y1, jitter):
    """Rays for rows y0..y1-1 of a w x h stereo picture, and their format letter for
    rtrace's -f option (f: binary float, a: text): raycmd.ray_command."""
    return raycmd.ray_command(config["raygen"], RUN.tools, w, h, y0, y1, jitter, VP, VIEW,
                              config["seed"], RUN.azimuth, RUN.pole)


def overture_command():
    """The overture's shell (a template for the rule's placeholders): its processes side
    by side, each its bands' rays (both eyes) into its own ambient file, then the files
    merged in order; a process that fails fails the job. The rays are written out here,
    so a dry run prints them."""
    fmt = ray_command(2, 2, 0, 2, 0.0)[1]
    run = ["pids="]
    for p, bands in enumerate(OVERTURE_BANDS):
        rays = "; ".join(ray_command(OW, OH, y0, y1, 0.0)[0] for y0, y1 in bands)
        run.append(f"{{{{ {rays}; }}}} | rtrace -h -f{fmt}d {{params.opts}} "
                   f"-af {{output.amb}}.p{p} {{input.oct}} > /dev/null 2>> {{log}} & "
                   f"pids=\"$pids $!\"")
    run.append("for p in $pids; do wait $p; done")
    parts = " ".join(f"{{output.amb}}.p{p}" for p in range(OVERTURE_PARTS))
    run.append(f"pids=; {shlex.quote(sys.executable)} "
               f"{shlex.quote(str(BASE / 'radpano' / 'ambfile.py'))} {{output.amb}} {parts}")
    return "; ".join(run)


def tiles_of(name):
    return raycmd.tile_ranges(render_size(name)[1], config["tiles"])


# ---------------------------------------------------------------- the sweep's points
# Each point is the render of its (factor, jitter) reduced by a Gaussian of its radius, so
# a radius never re-renders; its error against the reference is the accuracy study's.
SAMPLING = {True: "jit", False: "pc"}
SWEEP_RENDER = {(f, "jit"): f"os{f}" for f in SWEEP["factors"]}
SWEEP_RENDER.update({(f, "pc"): "A" if f == 1 else f"pc{f}" for f in SWEEP["factors"]})
SWEEP_POINTS = expand("x{factor}_{sampling}_r{radius}", factor=SWEEP["factors"],
                      sampling=[SAMPLING[j] for j in SWEEP["jitter"]], radius=SWEEP["radii"])

# ---------------------------------------------------------------- stage F
# Adaptive anti-aliasing (rules/adaptive.smk): passes over D's grid (D's factor, D's rays
# through eqrays -list), reconstructed with E's radius. A variant is one criterion
# threshold, "t<T>": stage F is config stages.F's, the sweep adds sweep.F_thresholds.
# Pass 0 is the first pass (one stratified subpixel per pixel); passes 1..F_PASSES refine.
FCFG = config["stages"]["F"]
F_FACTOR = config["stages"]["D"]["factor"]
F_RADIUS = config["stages"]["E"]["radius"]
F_PASSES = FCFG["max_passes"]
F_TILES = raycmd.tile_ranges(RUN.height * F_FACTOR, config["tiles"])


def f_variant(threshold):
    return f"t{float(threshold):g}"


F_VARIANT = f_variant(FCFG["threshold"])
F_SWEEP = [f_variant(t) for t in SWEEP.get("F_thresholds", [])]
F_ALL_VARIANTS = sorted({F_VARIANT, *F_SWEEP})     # a fixed order: params compare alike
F_GRID = f"-x {RUN.width} -y {RUN.height} -f {F_FACTOR} -stack 2 -wrap"


def f_criterion(variant):
    """aamark's criterion options for a variant ("t<T>") and config stages.F."""
    opts = f"-e {FCFG['encoding']} -t {variant[1:]} -d {FCFG['dilation']}"
    opts += f" -g {FCFG['geometry_score']}" if FCFG["geometry"] else " -nogeom"
    return opts + (" -w" if FCFG["solid_angle"] else "")


def f_ray_command(listfile, y0, y1):
    """The listed subset of D's rays (its render's rows y0..y1-1), and rtrace's input
    format letter: eqrays -list with D's options; for raygen cal, eqrays -compat -fa, which
    prints the cnt | rcalc rays number for number (with the forward azimuth as -az and the
    pole merge as -pole, as ray_command turns and fades D's render)."""
    w, h = RUN.width * F_FACTOR, RUN.height * F_FACTOR
    az = f"-az {RUN.azimuth:.17g} " if RUN.azimuth else ""
    cmd = (f"{RUN.tools}/eqrays -x {w} -y {h} -vp {VP[0]} {VP[1]} {VP[2]} {az}"
           f"-ipd {VIEW['ipd']} -ex {VIEW['ex']} -ez {VIEW['ez']} -rows {y0} {y1} "
           f"-list {listfile}{poles.eqrays_option(RUN.pole)}")
    if config["raygen"] == "eqrays":
        jit = f" -j {JITTER} -seed {config['seed']}" if JITTER else ""
        return f"{cmd}{jit} -ff", "f"
    return f"{cmd} -compat" + (f" -j {JITTER}" if JITTER else "") + " -fa", "a"


def f_jobs(variant):
    """The jobs whose cost is a variant's render (besides the overture): its passes."""
    return ([f"F_first_{variant}"] +
            [f"F_trace_{variant}_{k}_{t}" for k in range(F_PASSES + 1)
             for t in range(len(F_TILES))] +
            [f"F_mark_{variant}_{k}" for k in range(1, F_PASSES + 1)])


# ---------------------------------------------------------------- pricing a picture
# What scripts/rule_image_errors.py needs (rules/sweep.smk, rules/accuracy.smk): the names
# of the jobs whose cost a picture is (the overture and every tile of its render; their
# files <cpu_dir>/<job>.txt, exact, and <bench_dir>/<job>.tsv, peak memory, read by path:
# a tile's picture is temporary), sizes; and one row per sweep point.
ERROR_PARAMS = {
    "cpu_dir": f"{RES}/cpu",
    "bench_dir": f"{RES}/benchmarks",
    "overture_rays": OW * OH,
    "lighting_jobs": ["pmap_calibrated"],
    "render_jobs": {**{n: [f"render_{n}_{i}" for i in range(len(tiles_of(n)))] for n in RENDERS},
                    **{f"F_{v}": f_jobs(v) for v in F_ALL_VARIANTS}},
    "render_sizes": {n: list(render_size(n)) for n in RENDERS},
    "rays_files": {f"F_{v}": f"{RES}/F/{v}/rays.txt" for v in F_ALL_VARIANTS},
    "size": [RUN.width, RUN.height],
    "edge_fraction": ACC["edge_fraction"],
    # HDR-FLIP judges each picture at the headset-size panorama's pixels per degree
    "flip_ppd": RUN.device_profile["max_panorama_px"][0] / 360.0,
}
SWEEP_ENTRIES = [
    {"name": p, "kind": "sweep", "picture": f"{RES}/sweep/{p}.hdr",
     "render": SWEEP_RENDER[int(p.split("_")[0][1:]), p.split("_")[1]],
     "factor": int(p.split("_")[0][1:]), "jitter": p.split("_")[1] == "jit",
     "radius": float(p.split("_")[2][1:]), "filter_job": f"sweep_{p}"}
    for p in SWEEP_POINTS]
SWEEP_ENTRIES += [
    {"name": f"F_{v}", "kind": "sweep", "picture": f"{RES}/F/{v}/F.hdr", "render": f"F_{v}",
     "factor": F_FACTOR, "jitter": True, "radius": F_RADIUS, "filter_job": f"F_splat_{v}"}
    for v in F_SWEEP]


# ---------------------------------------------------------------- command lines
def calibration_input(wildcards):
    """The calibrated luminaire needs the fitted flux factor; the nominal one nothing."""
    return {"calibration": f"{RUN.calibration_from or SHARED}/calibration.json"} \
        if wildcards.variant == "calibrated" else {}


def filter_command(factor, radius):
    """Stages C-E: gaussfilt (photometric, wrapped seam, eyes apart) or the paper's pfilt."""
    if config["filter"] == "gaussfilt":
        return f"{RUN.tools}/gaussfilt -stack 2 -wrap -x /{factor} -y /{factor} -r {radius}"
    return f"pfilt -x /{factor} -y /{factor} -r {radius}"


def sun_filter(stage):
    """(factor, filter command or None, its window in output pixels) of a stage, for the
    suns' additions (rules/suns.smk): A and B their cells, C-E their filter, F E's."""
    if stage in ("A", "B"):
        return 1, None, 0.0
    f, r = ((F_FACTOR, F_RADIUS) if stage == "F" else
            (config["stages"][stage]["factor"], config["stages"][stage]["radius"]))
    return f, filter_command(f, r), 4.0 * r + 1.0


def tonemap_command():
    """Stage T: devtone (solid-angle weighted) or normtiff, with the device's flags."""
    flags = f"{config['tonemap_flags']} {device_flags(RUN.device_profile)}".strip()
    if config["tonemap"] == "devtone":
        weight = " -w -stack 2" if config["tonemap_solid_angle"] else ""
        return f"{RUN.tools}/devtone {flags}{weight}"
    return f"normtiff {flags}"


# ---------------------------------------------------------------- the viewer
VIEWER_DIR = f"{RES}/viewer"       # the headset viewer's static folder (rules/viewer.smk)

# ---------------------------------------------------------------- glare (rules/glare.smk)
# The glare stage (glare.stage, else the final stage), the gaze grid, the fisheye's side
# (no finer than the panorama's 180°), the eyes, and what `glare` (and, with
# glare.enabled, `all` and `study`) asks for.
GLARE_STAGE = config["glare"]["stage"] or FINAL
try:
    GLARE_GRID = glarelib.gaze_grid(config["glare"]["azimuth_step_deg"],
                                    config["glare"]["elevations_deg"])
except glarelib.GlareError as exc:
    raise WorkflowError(str(exc))
GLARE_SIZE = glarelib.fisheye_size(RUN.width, config["glare"]["resolution"])
GLARE_EYES = list(config["glare"]["eyes"])
GLARE_OUTPUTS = [f"{RES}/glare.csv", f"{RES}/glare.json", f"{RES}/glare.png",
                 f"{RES}/glare_sources.csv", f"{RES}/glare_sources.png"]
GLARE_DEFAULT = GLARE_OUTPUTS if config["glare"]["enabled"] else []
# a sky sweep's other skies (SKIES): each one's results folder, and what `all` and
# `study` ask of it (its own viewer is not made: this run's viewer switches between them)
SKY_RES = {n: f"{RES}/skies/{n}" for n in SKIES}


def sky_preset_outputs(wildcards):
    """The presets each of a sweep's other skies composes (its module's rule presets: the
    presets whose groups that sky has), asked for once every module is read."""
    return [f for n in SKIES for f in getattr(rules, f"sky_{n}_presets").input]


def sky_outputs(stages):
    """The files of the sweep's other skies that a target asks for: each sky's `stages`,
    their validation, stage T and its exports, provenance."""
    return [f for r in SKY_RES.values() for f in (
        *(f"{r}/{s}.hdr" for s in stages), *(f"{r}/validation_{s}.csv" for s in stages),
        f"{r}/{FINAL}_{RUN.device}.tif", f"{r}/{FINAL}_{RUN.device}.png", f"{r}/{FINAL}.exr",
        f"{r}/provenance.json")]
