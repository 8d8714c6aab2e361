# The sweep: Gaussian radius x oversampling factor x jitter over config `sweep` lists.
# Each point is the render of its (factor, jitter) reduced by a Gaussian of its radius:
# one render per (factor, jitter) — "os<N>" jittered, "pc<N>" pixel centres, "A" for pixel
# centres at 1x (rules/render.smk), shared with the stages — so a radius never re-renders.
# Every point's error against the converged reference: rules/accuracy.smk.

SWEEP = config["sweep"]
SAMPLING = {True: "jit", False: "pc"}


# the render a sweep point filters, per (factor, sampling)
SWEEP_RENDER = {(f, "jit"): f"os{f}" for f in SWEEP["factors"]}
SWEEP_RENDER.update({(f, "pc"): "A" if f == 1 else f"pc{f}" for f in SWEEP["factors"]})


# what scripts/rule_image_errors.py needs to price a picture: the names of the jobs whose
# cost it is (the overture and every tile of its render; their files RES/cpu/<job>.txt,
# exact, and RES/benchmarks/<job>.tsv, peak memory, read by path: a tile's picture is
# temporary), sizes
ERROR_PARAMS = {
    "results": RES,
    "overture_rays": OW * OH,
    "lighting_jobs": ["pmap_calibrated"],
    "render_jobs": {n: [f"render_{n}_{i}" for i in range(len(tiles_of(n)))] for n in RENDERS},
    "render_sizes": {n: list(render_size(n)) for n in RENDERS},
    "size": [W, H],
    "edge_fraction": config["accuracy"]["edge_fraction"],
}

SWEEP_POINTS = expand("x{factor}_{sampling}_r{radius}", factor=SWEEP["factors"],
                      sampling=[SAMPLING[j] for j in SWEEP["jitter"]], radius=SWEEP["radii"])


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
        TIMED.format("{params.cmd} {input} > {output.hdr} 2> {log}")


# one row per sweep point for scripts/rule_image_errors.py
SWEEP_ENTRIES = [
    {"name": p, "kind": "sweep", "picture": f"{RES}/sweep/{p}.hdr",
     "render": SWEEP_RENDER[int(p.split("_")[0][1:]), p.split("_")[1]],
     "factor": int(p.split("_")[0][1:]), "jitter": p.split("_")[1] == "jit",
     "radius": float(p.split("_")[2][1:]), "filter_job": f"sweep_{p}"}
    for p in SWEEP_POINTS]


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


rule sweep:
    input:
        f"{RES}/sweep/sweep.csv",
