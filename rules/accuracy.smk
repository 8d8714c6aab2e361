# What accuracy costs in time: the converged reference, each stage's and sweep point's
# image error and CPU time, error against time as a figure, and the study-area contact
# sheet (the paper's Figure 8). Targets `accuracy` (and `sweep`) in the Snakefile; not
# part of `all`.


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
        cmd=f"{RUN.tools}/gaussfilt -stack 2 -x /{REF_FACTOR} -y /{REF_FACTOR}",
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
    {"name": "F", "kind": "stage", "picture": f"{RES}/F.hdr", "render": f"F_{F_VARIANT}",
     "factor": F_FACTOR, "jitter": True, "radius": F_RADIUS,
     "filter_job": f"F_splat_{F_VARIANT}"},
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
        areas=STUDY_AREAS,
        zoom=ACC["zoom"],
        stages=STAGES,
    log:
        f"{RES}/logs/contact_sheet.log",
    script:
        "../scripts/rule_contact_sheet.py"
