# Suns and small lamps conserved (radpano/sunsplat.py, radpano/lamps.py): the renders never
# see a sun or a lamp smaller than small_lamps.max_pixels (rules/common.smk SUNS, LAMPS: its
# material is `illum` in their octrees, a light for shadow rays only); its light is
# added to each stage by the disc's share of each pixel. sun_samples traces the disc from
# each eye through the octree with the sun in view and the one without (their difference:
# the sun as the eye sees it, glass and mullions included); sun_additions gives each
# stage's pixels their share (A, B the output's cells; C-F the N-times cells through the
# stage's own filter); sun_stage adds them to the stage (pixadd, streaming). Without a sun
# none of this runs and the stage rules write the stages themselves.

if SUNS or LAMPS:
    rule sun_samples:
        input:
            plan=PLAN,
            visible=f"{RES}/scene/nominal_visible.oct",
            hidden=f"{RES}/scene/nominal.oct",
        output:
            f"{RES}/suns/samples.json",
        params:
            materials=SUNS,
            lamps=[x.as_dict() for x in LAMPS],
            viewpoint=VP,
            view=VIEW,
            azimuth=RUN.azimuth,
            samples=config["suns"]["samples"],
            finest=RUN.width * max(F_FACTOR, *(config["stages"][x]["factor"] for x in "CDE")),
            rtrace=lambda w_, input: planner.plan_options(input.plan, "-"),
        log:
            f"{RES}/logs/sun_samples.log",
        script:
            "../scripts/rule_sun_samples.py"

    rule sun_additions:
        input:
            f"{RES}/suns/samples.json",
        output:
            f"{RES}/suns/{{stage}}.txt",
        wildcard_constraints:
            stage="[A-F]",
        params:
            size=[RUN.width, RUN.height],
            azimuth=RUN.azimuth,
            factor=lambda w_: sun_filter(w_.stage)[0],
            filter=lambda w_: sun_filter(w_.stage)[1],
            reach=lambda w_: sun_filter(w_.stage)[2],
        log:
            f"{RES}/logs/sun_additions_{{stage}}.log",
        script:
            "../scripts/rule_sun_additions.py"

    rule sun_stage:
        input:
            pic=f"{NOSUN}/{{stage}}.hdr",
            adds=f"{RES}/suns/{{stage}}.txt",
        output:
            f"{RES}/{{stage}}.hdr",
        wildcard_constraints:
            stage="[A-F]",
        log:
            f"{RES}/logs/sun_stage_{{stage}}.log",
        shell:
            "{RUN.tools}/pixadd {input.adds} {input.pic} > {output} 2> {log}"
