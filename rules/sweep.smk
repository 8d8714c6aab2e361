# The sweep: Gaussian radius x oversampling factor x jitter over config `sweep` lists
# (its points and their renders: rules/common.smk). Each point filters a render shared with
# the stages, so a radius never re-renders; every point's error against the converged
# reference is one table.


rule sweep_filter:
    input:
        lambda w_: f"{RES}/render_{SWEEP_RENDER[int(w_.factor), w_.sampling]}.hdr",
    output:
        hdr=f"{RES}/sweep/x{{factor}}_{{sampling}}_r{{radius}}.hdr",
        cpu=f"{RES}/cpu/sweep_x{{factor}}_{{sampling}}_r{{radius}}.txt",
    wildcard_constraints:
        factor="[0-9]+",
        sampling="jit|pc",
        radius="[0-9.]+",
    params:
        cmd=lambda w_: filter_command(int(w_.factor), w_.radius),
    log:
        f"{RES}/logs/sweep_x{{factor}}_{{sampling}}_r{{radius}}.log",
    benchmark:
        f"{RES}/benchmarks/sweep_x{{factor}}_{{sampling}}_r{{radius}}.tsv"
    resources:
        mem_mb=500,
    shell:
        timed("{params.cmd} {input} > {output.hdr} 2> {log}")


rule sweep_table:
    input:
        pictures=[e["picture"] for e in SWEEP_ENTRIES],
        reference=f"{RES}/reference.hdr",
    output:
        report(f"{RES}/sweep/sweep.csv", caption="../report/sweep.rst", category="Accuracy",
               labels={"table": "sweep"}),
    params:
        entries=SWEEP_ENTRIES,
        **ERROR_PARAMS,
    log:
        f"{RES}/logs/sweep_table.log",
    script:
        "../scripts/rule_image_errors.py"
