# What accuracy costs in time: the converged reference, image error and CPU time per stage
# and sweep point, lighting accuracy per ambient setting, the study-area contact sheet
# (the paper's Figure 8) and the inputs of the Snakemake report.
#   snakemake --cores 2 sweep accuracy lighting      then   snakemake --report results/report.html
# None of these targets is part of `all`.

ACC = config["accuracy"]
REF_FACTOR = ACC["reference_factor"]

report: "../report/workflow.rst"


rule reference:
    # the same overture, jittered at REF_FACTOR x, each output pixel the box mean of its
    # REF_FACTOR² samples (gaussfilt without -r; -stack 2: the eyes never mix)
    input:
        f"{RES}/render_os{REF_FACTOR}.hdr",
    output:
        f"{RES}/reference.hdr",
    log:
        f"{RES}/logs/reference.log",
    benchmark:
        f"{RES}/benchmarks/reference.tsv"
    params:
        cmd=f"{TOOLS}/gaussfilt -stack 2 -x /{REF_FACTOR} -y /{REF_FACTOR}",
    resources:
        mem_mb=500,
    shell:
        "{params.cmd} {input} > {output} 2> {log}"


# one row per stage for scripts/rule_image_errors.py (A, B unfiltered: no filter cost)
STAGE_ENTRIES = [
    {"name": "A", "kind": "stage", "picture": f"{RES}/A.hdr", "render": "A", "factor": 1,
     "jitter": False, "radius": ""},
    {"name": "B", "kind": "stage", "picture": f"{RES}/B.hdr", "render": "os1", "factor": 1,
     "jitter": True, "radius": ""},
    *({"name": s, "kind": "stage", "picture": f"{RES}/{s}.hdr", "render": STAGE_RENDER[s],
       "factor": config["stages"][s]["factor"], "jitter": True,
       "radius": config["stages"][s]["radius"], "filter_job": f"filter_{s}"}
      for s in "CDE"),
]


rule accuracy_table:
    input:
        pictures=[e["picture"] for e in STAGE_ENTRIES + SWEEP_ENTRIES],
        reference=f"{RES}/reference.hdr",
    output:
        report(f"{RES}/accuracy.csv", caption="../report/accuracy_csv.rst",
               category="Accuracy", labels={"table": "image error and cost"}),
    params:
        entries=STAGE_ENTRIES + SWEEP_ENTRIES,
        **ERROR_PARAMS,
    log:
        f"{RES}/logs/accuracy_table.log",
    script:
        "../scripts/rule_image_errors.py"


rule accuracy_plot:
    input:
        f"{RES}/accuracy.csv",
    output:
        report(f"{RES}/accuracy.png", caption="../report/accuracy_png.rst",
               category="Accuracy", labels={"figure": "error vs CPU time"}),
    log:
        f"{RES}/logs/accuracy_plot.log",
    script:
        "../scripts/rule_accuracy_plot.py"


rule contact_sheet:
    input:
        stages=expand(f"{RES}/{{stage}}.hdr", stage=STAGES),
        reference=f"{RES}/reference.hdr",
    output:
        report(f"{RES}/figure8.png", caption="../report/figure8.rst", category="Stages",
               labels={"figure": "study areas a1-a4 (Figure 8)"}),
    params:
        areas=ACC["study_areas"],
        zoom=ACC["zoom"],
        stages=STAGES,
    log:
        f"{RES}/logs/contact_sheet.log",
    script:
        "../scripts/rule_contact_sheet.py"


# ---------------------------------------------------------------- lighting accuracy
# Each setting traces the reference points and a grid of directions with a fresh ambient
# cache (scripts/rule_lighting.py), around the plan's own options ("base"):
#   ab<N>        deep -ab N without a photon map (-lr and -lw follow -ab, as the plan sets)
#   ad<N>, aa<V> the plan's own method with one ambient option changed
#   pm<N>_bw<B>  a global photon map of N photons gathered with bandwidth B (-ab 1)
#   paper        the paper's rtrace options (accuracy.paper)
#   converged    the reference: the plan's method at accuracy.converged's quality (a photon
#                map of converged.photons, or deep -ab converged.ab) ...
#   deep         ... checked by an independent method, path tracing: deep -ab check.ab
#                without the ambient cache (-aa 0, -ad check.ad) or a photon map;
#                lighting_table fails when the two differ by more than check.agreement
# rtrace's own are the plan's (plan.json, when rules/common.smk defines PLAN) or else the
# config's rtrace block.
LIGHTING_PLAN = {"plan": PLAN} if "PLAN" in globals() else {}
CONV = dict(ACC["converged"])
CHECK = dict(ACC["check"])
CONV_SET = {k: CONV[k] for k in ("aa", "ad", "as", "ar") if k in CONV}
LIGHTING = {
    "base": {"method": "plan"},
    "converged": {"method": "photon_map", "photons": CONV["photons"],
                  "bandwidth": CONV["bandwidth"], "set": CONV_SET, "or_ambient": CONV["ab"]},
    "deep": {"method": "ambient", "ab": CHECK["ab"],
             "set": {"aa": 0, "ad": CHECK["ad"], "as": 0}},
}
LIGHTING_ROWS = []                  # (option, value, setting)
for _v in ACC["ab"]:
    LIGHTING[f"ab{_v}"] = {"method": "ambient", "ab": _v}
    LIGHTING_ROWS.append(("ab", _v, f"ab{_v}"))
for _opt in ("ad", "aa"):
    for _v in ACC[_opt]:
        LIGHTING[f"{_opt}{_v}"] = {"method": "plan", "set": {_opt: _v}}
        LIGHTING_ROWS.append((_opt, _v, f"{_opt}{_v}"))
for _n in ACC["photons"]:
    for _b in ACC["bandwidths"]:
        LIGHTING[f"pm{_n}_bw{_b}"] = {"method": "photon_map", "photons": _n, "bandwidth": _b}
        LIGHTING_ROWS.append(("photons", f"{_n}/{_b}", f"pm{_n}_bw{_b}"))
if ACC["paper"]:
    LIGHTING["paper"] = {"method": "plan", "set": {**ACC["paper"], "ap": None}}
    LIGHTING_ROWS.append(("paper", "", "paper"))


rule lighting_point:
    input:
        unpack(lambda w_: LIGHTING_PLAN),
        oct=f"{RES}/scene/calibrated.oct",
        points=f"{SC['dir']}/{SC['points']}",
    output:
        f"{RES}/lighting/{{setting}}.json",
    wildcard_constraints:
        setting="|".join(sorted(LIGHTING, key=len, reverse=True)).replace(".", r"\."),
    params:
        base=wc.rtrace_options(config["rtrace"]).split(),
        spec=lambda w_: LIGHTING[w_.setting],
        viewpoint=SC["viewpoint"],
        samples=ACC["point_samples"],
        grid=ACC["grid"],
    log:
        f"{RES}/logs/lighting_{{setting}}.log",
    benchmark:
        f"{RES}/benchmarks/lighting_{{setting}}.tsv"
    threads: 1
    script:
        "../scripts/rule_lighting.py"


rule lighting_table:
    input:
        settings=expand(f"{RES}/lighting/{{s}}.json", s=sorted(LIGHTING)),
        points=f"{SC['dir']}/{SC['points']}",
    output:
        csv=report(f"{RES}/lighting.csv", caption="../report/lighting_csv.rst",
                   category="Lighting", labels={"table": "lighting accuracy and cost"}),
        png=report(f"{RES}/lighting.png", caption="../report/lighting_png.rst",
                   category="Lighting", labels={"figure": "lighting error vs CPU time"}),
    params:
        rows=LIGHTING_ROWS,
        settings=sorted(LIGHTING),
        agreement=CHECK["agreement"],
        benches={s: f"{RES}/benchmarks/lighting_{s}.tsv" for s in LIGHTING},
    log:
        f"{RES}/logs/lighting_table.log",
    script:
        "../scripts/rule_lighting_table.py"


# ---------------------------------------------------------------- the report's own inputs
rule stage_preview:
    # each stage for the report: the same fixed display mapping as the contact sheet
    input:
        picture=f"{RES}/{{stage}}.hdr",
        reference=f"{RES}/reference.hdr",
    output:
        report(f"{RES}/preview/{{stage}}.png", caption="../report/stage.rst",
               category="Stages", labels={"stage": "{stage}"}),
    wildcard_constraints:
        stage="[A-E]|reference",
    log:
        f"{RES}/logs/preview_{{stage}}.log",
    script:
        "../scripts/rule_contact_sheet.py"


rule report_tables:
    # validation and timings as report items (validate.smk's outputs are not report()-flagged)
    input:
        validation=f"{RES}/validation.csv",
        accuracy=f"{RES}/accuracy.csv",
    output:
        validation=report(f"{RES}/report/validation.csv", caption="../report/validation.rst",
                          category="Validation", labels={"table": "reference points"}),
        timings=report(f"{RES}/report/timings.csv", caption="../report/timings.rst",
                       category="Timings", labels={"table": "every benchmark"}),
    params:
        benchmarks=f"{RES}/benchmarks",
    log:
        f"{RES}/logs/report_tables.log",
    script:
        "../scripts/rule_report_tables.py"


rule lighting_noise:
    # the photon map's own noise in a picture (two photon maps, two seeds) beside E's
    # anti-aliasing error (scripts/rule_lighting_noise.py)
    input:
        oct=f"{RES}/scene/calibrated.oct",
        plan=PLAN,
        pmap=pmap_of("calibrated"),
        reference=f"{RES}/reference.hdr",
        e=f"{RES}/E.hdr",
    output:
        f"{RES}/lighting_noise.json",
    params:
        size=[W, H],
        rays=ray_command(W, H, 0, H, 0.0)[0],
        fmt=ray_command(W, H, 0, H, 0.0)[1],
        seed=ACC["noise"]["seed"],
        flat_fraction=ACC["noise"]["flat_fraction"],
    log:
        f"{RES}/logs/lighting_noise.log",
    benchmark:
        f"{RES}/benchmarks/lighting_noise.tsv"
    threads: 1
    script:
        "../scripts/rule_lighting_noise.py"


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
