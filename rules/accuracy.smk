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
# One ambient option at a time (ab, ad, aa over the config lists) around rtrace's own
# options; "converged": rtrace's own with accuracy.converged's replacing them. rtrace's own
# are the plan's (plan.json, when rules/common.smk defines PLAN: known once the plan rule
# ran) or else the config's rtrace block (known now: a value equal to it is "base").
LIGHTING_PLAN = {"plan": PLAN} if "PLAN" in globals() else {}
BASE_RTRACE = {} if LIGHTING_PLAN else dict(config["rtrace"])
LIGHTING = {"base": {}, "converged": dict(ACC["converged"])}     # overrides of rtrace's own
LIGHTING_ROWS = []                  # (option, value, setting)
for _opt in ("ab", "ad", "aa"):
    for _v in ACC[_opt]:
        _name = "base" if BASE_RTRACE.get(_opt) == _v else f"{_opt}{_v}"
        LIGHTING.setdefault(_name, {_opt: _v})
        LIGHTING_ROWS.append((_opt, _v, _name))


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
        overrides=lambda w_: LIGHTING[w_.setting],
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


rule accuracy:
    input:
        f"{RES}/accuracy.csv",
        f"{RES}/accuracy.png",
        f"{RES}/figure8.png",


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
