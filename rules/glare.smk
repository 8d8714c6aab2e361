# Glare where the participant looks (radpano/glare.py): for every gaze direction of the
# grid (glare.azimuth_step_deg round, glare.elevations_deg) and each eye, eq2fish resamples
# the glare stage's linear panorama into a 180° angular fisheye (luminance conserved: the
# suns and small lamps the stages hold keep their flux) and evalglare -d evaluates it.
# glare_eye: one eye's rows (glare/<eye>.json); glare_table: glare.csv (one row a
# direction and eye), glare.json (the viewer's readout), glare.png (DGP and Ev against
# azimuth, in the report). `snakemake glare`; `all`, `study` and `headset` include it.

rule glare_eye:
    input:
        pano=f"{RES}/{GLARE_STAGE}.hdr",
        tool=f"{RUN.tools}/eq2fish",
    output:
        f"{RES}/glare/{{eye}}.json",
    wildcard_constraints:
        eye="left|right",
    params:
        grid=GLARE_GRID,
        size=GLARE_SIZE,
        forward=RUN.azimuth,
        viewpoint=VP,
        options=config["glare"]["evalglare"],
        tools=RUN.tools,
    log:
        f"{RES}/logs/glare_{{eye}}.log",
    script:
        "../scripts/rule_glare_eye.py"


rule glare_table:
    input:
        expand(f"{RES}/glare/{{eye}}.json", eye=GLARE_EYES),
    output:
        csv=f"{RES}/glare.csv",
        json=f"{RES}/glare.json",
        png=report(f"{RES}/glare.png", caption="../report/glare.rst", category="Glare",
                   labels={"figure": "DGP and Ev by gaze direction"}),
    params:
        stage=GLARE_STAGE,
        size=GLARE_SIZE,
        forward=RUN.azimuth,
        viewpoint=VP,
        title=f"{SCENE.name}: glare by gaze direction (stage {GLARE_STAGE}, evalglare)",
    log:
        f"{RES}/logs/glare_table.log",
    script:
        "../scripts/rule_glare_table.py"


rule glare:
    input:
        GLARE_OUTPUTS,
    localrule: True
