# The Snakemake report (`snakemake --report results/report.html` after the report_inputs
# target): its front page, each stage as a preview, and the validation and timing tables
# as report items. The figures and tables of the studies are flagged report() where their
# rules make them (rules/accuracy.smk, rules/lighting.smk, rules/sweep.smk).

report: "../report/workflow.rst"


rule stage_preview:
    # each stage for the report: the same fixed display mapping as the contact sheet
    input:
        picture=f"{RES}/{{stage}}.hdr",
        reference=f"{RES}/reference.hdr",
    output:
        report(f"{RES}/preview/{{stage}}.png", caption="../report/stage.rst",
               category="Stages", labels={"stage": "{stage}"}),
    wildcard_constraints:
        stage="[A-F]|reference",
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
