# Rendering: one frozen overture ambient file, then each render in row tiles (jobs), each
# tile from its own copy of the overture, assembled into render_<name>.hdr.
#
# Renders: "A" = pixel centres at the output size; "os<N>" = jittered at N x the output
# size (os1 for B, and one per oversampling factor of C/D/E: E reuses D's render).

VIEW = config["view"]
VP = SC["viewpoint"]
JITTER = float(config["jitter"])
STAGE_RENDER = {"A": "A", "B": "os1"}
STAGE_RENDER.update({s: f"os{config['stages'][s]['factor']}" for s in "CDE"})
RENDERS = {"A": (1, 0.0)}
RENDERS.update({name: (int(name[2:]), JITTER) for name in STAGE_RENDER.values() if name != "A"})
# the sweep's and the reference's (rules/sweep.smk, rules/accuracy.smk): "os<N>" jittered and
# "pc<N>" pixel centres at N x (pc1 is A); a factor a stage uses shares its render
RENDERS.update({f"os{n}": (n, JITTER) for n in
                [*config["sweep"]["factors"], config["accuracy"]["reference_factor"]]})
RENDERS.update({f"pc{n}": (n, 0.0) for n in config["sweep"]["factors"] if n > 1})
OVERTURE_FACTOR = float(config["overture"]["factor"])
OW = max(2, round(W * OVERTURE_FACTOR))              # overture ray set: pixel centres
OH = max(2, round(H * OVERTURE_FACTOR / 2) * 2)


rule overture:
    input:
        oct=f"{RES}/scene/calibrated.oct",
        plan=PLAN,
        pmap=pmap_of("calibrated"),
    output:
        amb=f"{RES}/overture.amb",
        cpu=f"{RES}/cpu/overture.txt",
    params:
        rays=ray_command(OW, OH, 0, OH, 0.0)[0],
        fmt=ray_command(2, 2, 0, 2, 0.0)[1],
        opts=plan_opts,
    log:
        f"{RES}/logs/overture.log",
    benchmark:
        f"{RES}/benchmarks/overture.tsv"
    threads: 1
    shell:
        # the values traced are thrown away: what is kept is the ambient cache they fill
        "rm -f {output.amb}; " + TIMED.format(
            "{params.rays} | rtrace -h -f{params.fmt}d {params.opts} "
            "-af {output.amb} {input.oct} > /dev/null 2> {log}")


rule render_tile:
    input:
        oct=f"{RES}/scene/calibrated.oct",
        plan=PLAN,
        pmap=pmap_of("calibrated"),
        amb=f"{RES}/overture.amb",
    output:
        hdr=temp(f"{RES}/tiles/{{render}}_{{tile}}.hdr"),
        cpu=f"{RES}/cpu/render_{{render}}_{{tile}}.txt",
    wildcard_constraints:
        render="A|os[0-9]+|pc[0-9]+",
        tile="[0-9]+",
    params:
        w=lambda w_: render_size(w_.render)[0],
        rows=lambda w_: tiles_of(w_.render)[int(w_.tile)][1] - tiles_of(w_.render)[int(w_.tile)][0],
        rays=lambda w_: ray_command(*render_size(w_.render), *tiles_of(w_.render)[int(w_.tile)],
                                    RENDERS[w_.render][1])[0],
        fmt=lambda w_: ray_command(2, 2, 0, 2, RENDERS[w_.render][1])[1],
        opts=plan_opts,
    log:
        f"{RES}/logs/render_{{render}}_{{tile}}.log",
    benchmark:
        f"{RES}/benchmarks/render_{{render}}_{{tile}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    shell:
        # a private copy of the frozen overture: the tile may add values, nobody else sees them
        # (named after the tile, so the command line in the header is the same every run)
        "amb={output.hdr}.amb; trap 'rm -f $amb' EXIT; cp {input.amb} $amb; " + TIMED.format(
            "{params.rays} | rtrace -f{params.fmt}c -x {params.w} -y {params.rows} "
            "{params.opts} -af $amb {input.oct} > {output.hdr} 2> {log}")


rule assemble:
    input:
        lambda w_: [f"{RES}/tiles/{w_.render}_{i}.hdr" for i in range(len(tiles_of(w_.render)))],
    output:
        f"{RES}/render_{{render}}.hdr",
    wildcard_constraints:
        render="A|os[0-9]+|pc[0-9]+",
    log:
        f"{RES}/logs/assemble_{{render}}.log",
    shell:
        "{TOOLS}/hdrstack {input} > {output} 2> {log}"


rule stage_unfiltered:
    input:
        lambda w_: f"{RES}/render_{STAGE_RENDER[w_.stage]}.hdr",
    output:
        f"{RES}/{{stage}}.hdr",
    wildcard_constraints:
        stage="A|B",
    log:
        f"{RES}/logs/stage_{{stage}}.log",
    shell:
        "cp {input} {output} 2> {log}"
