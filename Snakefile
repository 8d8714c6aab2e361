# radpano — the workflow: the rule files (rules/*.smk) and the targets.
#   snakemake --cores 2 all                          default config (small, minutes)
#   snakemake --cores 2 all --configfile config/paper.yaml   the paper's size and quality
#   snakemake --cores 2 headset                      the study picture at the device's size
from snakemake.utils import min_version

min_version("9.0")

# The rule files, one concern each, in the order the data flows. rules/common.smk comes
# first: it sets the run up (config, Radiance's environment, the scene and device: RUN,
# RES) and defines every name more than one file uses (the stage and render tables, the
# factor lists, the command-line helpers); the others only define rules.
include: "rules/common.smk"      # (no rules) RUN, PLAN, STAGES, RENDERS, SWEEP_*, ERROR_PARAMS, helpers
include: "rules/scene.smk"       # luminaires (nominal, calibrated), octrees, the flux calibration
include: "rules/plan.smk"        # plan.json: the rtrace options the scene calls for
include: "rules/pmap.smk"        # the photon maps (pmap/nominal.gpm, pmap/calibrated.gpm)
include: "rules/render.smk"      # overture.amb, every render_<name>.hdr in tiles; stages A, B
include: "rules/filter.smk"      # stages C, D, E (gaussfilt or pfilt)
include: "rules/adaptive.smk"    # stage F: F/<variant>/pass<k>.list/.smp, F.hdr
include: "rules/suns.smk"        # suns conserved: suns/samples.json, suns/<stage>.txt, each stage + its sun
include: "rules/tonemap.smk"     # stage T (E_<device>.tif) and its PNG, E.exr
include: "rules/validate.smk"    # stage V: validation_<stage>.csv, validation.csv
include: "rules/provenance.smk"  # provenance.json
include: "rules/sweep.smk"       # sweep/x<N>_<jit|pc>_r<R>.hdr, sweep/sweep.csv
include: "rules/accuracy.smk"    # reference.hdr, accuracy.csv/.png, figure8.png
include: "rules/lighting.smk"    # lighting/<setting>.json, lighting.csv/.png, lighting_noise.json
include: "rules/report.smk"      # the report's previews and tables (preview/, report/)
include: "rules/presets.smk"     # presets/<preset>/: each stage composed from the light groups, T, V
include: "rules/viewer.smk"      # viewer/: the WebXR headset page, its libraries, T.png, A–E.hdr
include: "rules/glare.smk"       # glare/<eye>.json, glare.csv/.json/.png: glare by gaze direction


# ---------------------------------------------------------------- targets
# `localrule: True` (here and on the cheap bookkeeping rules): it runs where snakemake
# runs, never as a cluster job
rule all:
    # every stage, its validation, stage T and its exports, provenance, the headset viewer
    input:
        expand(f"{RES}/{{stage}}.hdr", stage=STAGES),
        expand(f"{RES}/validation_{{stage}}.csv", stage=STAGES),
        f"{RES}/validation.csv",
        f"{RES}/{FINAL}_{RUN.device}.tif",
        f"{RES}/{FINAL}_{RUN.device}.png",
        f"{RES}/{FINAL}.exr",
        f"{RES}/provenance.json",
        VIEWER_DIR,
        PRESET_OUTPUTS,                   # lighting presets, when config or scene has some
        sky_outputs(STAGES),              # a sky sweep's other skies
        sky_preset_outputs,               # ... and the presets each one composes
        GLARE_DEFAULT,                    # glare by gaze direction (glare.enabled)
    default_target: RUN.folder is None    # not the headset run's `all` (below)
    localrule: True


# What a study shows in the headset, at this run's size: the final stage, its validation,
# stage T of it and its exports, provenance, the viewer (A-E only where the final stage
# needs them). The headset target below is this at the device's size.
rule study:
    input:
        f"{RES}/{FINAL}.hdr",
        f"{RES}/validation_{FINAL}.csv",
        f"{RES}/{FINAL}_{RUN.device}.tif",
        f"{RES}/{FINAL}_{RUN.device}.png",
        f"{RES}/{FINAL}.exr",
        f"{RES}/provenance.json",
        VIEWER_DIR,
        PRESET_OUTPUTS,
        sky_outputs([FINAL]),
        sky_preset_outputs,
        GLARE_DEFAULT,
    localrule: True


# The lighting presets alone (part of `all` and `study` when there are presets)
rule presets:
    input:
        PRESET_OUTPUTS,
    localrule: True


# The headset viewer alone (part of `all`): serve it with bin/serve (make view)
rule viewer:
    input:
        VIEWER_DIR,
    localrule: True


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
        GLARE_DEFAULT,


# ---------------------------------------------------------------- the headset target
# `snakemake --cores 2 headset`: rule study in a run of its own at the device's full size
# (config headset: its stage, size, tiles and folder, results/<scene>/headset/). That run
# is this workflow again as a Snakemake module with runconfig.headset_config's
# config, its rules named headset_<rule>; its outputs share nothing with the default run's
# (a size of their own), so the two never overwrite each other.
if RUN.folder is None:
    module headset_run:
        snakefile: str(BASE / "Snakefile")
        config: runconfig.headset_config(config)

    use rule * from headset_run as headset_*

    rule headset:
        input:
            rules.headset_study.input,
        localrule: True


# ---------------------------------------------------------------- the light groups
# Each light group (config lighting, rules/common.smk GROUPS) is rendered by a run of its
# own: this workflow again as a Snakemake module (as the headset's) with
# runconfig.group_config's config, its rules named group_<g>_<rule>, its files in
# <results>/groups/<g>/. What the `module` and `use rule` statements do, written out
# because the groups are known only once the config is read.
for _group in GROUPS:
    workflow.module(name=f"group_{_group}_run", snakefile=str(BASE / "Snakefile"),
                    config=runconfig.group_config(config, _group, RES))
    workflow.userule(rules=["*"], from_module=f"group_{_group}_run", exclude_rules=[],
                     name_modifier=f"group_{_group}_*", lineno=0)(lambda: None)


# ---------------------------------------------------------------- a sky sweep
# Each sky of config sky after the first (rules/common.smk SKIES) is rendered by a run of
# its own, as a light group is: this workflow again as a module with runconfig.sky_config's
# config, its rules named sky_<name>_<rule>, its files in <results>/skies/<name>/.
for _sky in SKIES:
    workflow.module(name=f"sky_{_sky}_run", snakefile=str(BASE / "Snakefile"),
                    config=runconfig.sky_config(config, _sky, RES))
    workflow.userule(rules=["*"], from_module=f"sky_{_sky}_run", exclude_rules=[],
                     name_modifier=f"sky_{_sky}_*", lineno=0)(lambda: None)
