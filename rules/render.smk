# Rendering: rays for the stereo equirect picture, traced by rtrace.

W = config["output"]["width"]
H = config["output"]["height"]
VIEW = config["view"]
VP = SC["viewpoint"]


def cal_rays(w, h, cal="view360stereo.cal"):
    """The reference ray generator: cnt | rcalc with Radiance's view360stereo.cal."""
    e = (f"XD:{w};YD:{h};X:{VP[0]};Y:{VP[1]};Z:{VP[2]};"
         f"IPD:{VIEW['ipd']};EX:{VIEW['ex']};EZ:{VIEW['ez']}")
    return f"cnt {h} {w} | rcalc -f {cal} -e '{e}'"


rule render_A:
    input:
        oct=f"{RES}/scene/calibrated.oct",
    output:
        f"{RES}/A.hdr",
    params:
        rays=cal_rays(W, H),
        opts=" ".join(RTRACE),
    log:
        f"{RES}/logs/render_A.log",
    benchmark:
        f"{RES}/benchmarks/render_A.tsv"
    threads: 1
    shell:
        "{params.rays} | rtrace -fac -x {W} -y {H} {params.opts} {input.oct} > {output} 2> {log}"
