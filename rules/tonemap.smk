# Stage T: the final stage (config run.final_stage: E, or the headset target's) tone-mapped to the device (gamut, Lmax, gamma) as a TIFF, and the
# exports: PNG of it for Unity's Skybox/Panoramic (3D layout Over-Under, tint white) and
# web viewers, and the final stage as linear EXR (cd/m² / 179 per channel) for HDR skyboxes.


rule tonemap:
    input:
        f"{RES}/{FINAL}.hdr",
    output:
        f"{RES}/{FINAL}_{RUN.device}.tif",
    params:
        cmd=tonemap_command(),
    log:
        f"{RES}/logs/tonemap.log",
    benchmark:
        f"{RES}/benchmarks/tonemap.tsv"
    resources:
        mem_mb=500,
    shell:
        "{params.cmd} {input} {output} 2> {log}"


rule export_png:
    input:
        f"{RES}/{FINAL}_{RUN.device}.tif",
    output:
        f"{RES}/{FINAL}_{RUN.device}.png",
    localrule: True                # bookkeeping: where snakemake runs
    log:
        f"{RES}/logs/export_png.log",
    shell:
        "oiiotool {input} -d uint8 -o {output} > {log} 2>&1"


rule export_exr:
    input:
        f"{RES}/{FINAL}.hdr",
    output:
        f"{RES}/{FINAL}.exr",
    localrule: True                # bookkeeping: where snakemake runs
    log:
        f"{RES}/logs/export_exr.log",
    script:
        "../scripts/rule_export_exr.py"
