# Provenance: what made these results (Radiance, our tools, the project's commit, config).


rule provenance:
    input:
        expand(f"{RES}/{{stage}}.hdr", stage=STAGES),
    output:
        f"{RES}/provenance.json",
    params:
        radiance=RADIANCE_VERSION,
        config=config,
        device=DEV,
        size=[W, H],
        base=str(BASE),
        tools=TOOLS,
    log:
        f"{RES}/logs/provenance.log",
    script:
        "../scripts/rule_provenance.py"
