# Glare where the participant looks (radpano/glare.py): for every gaze direction of the
# grid (glare.azimuth_step_deg round, glare.elevations_deg) and each eye, eq2fish resamples
# the glare stage's linear panorama into a 180° angular fisheye (luminance conserved: the
# suns and small lamps the stages hold keep their flux) and evalglare -d evaluates it.
# glare_eye: one eye's rows (glare/<eye>.json); glare_table: glare.csv (one row a
# direction and eye), glare.json (the viewer's readout), glare.png (DGP and Ev against
# azimuth, in the report), glare_sources.csv and .png (each glare source's world direction,
# mapped in the report). `snakemake glare`; `all`, `study` and `headset` include it.

# With suns or small lamps conserved (rules/suns.smk), the fisheyes are resampled from the
# stage without them (nosun/) and each source's samples are added at the fisheye's own
# resolution (glare.fisheye_additions, pixadd): its flux and its own size, not its spread
# over the panorama's pixels and the stage's filter.
rule glare_eye:
    input:
        pano=f"{NOSUN}/{GLARE_STAGE}.hdr",
        tool=f"{RUN.tools}/eq2fish",
        **({"samples": f"{RES}/suns/samples.json", "pixadd": f"{RUN.tools}/pixadd"}
           if SUNS or LAMPS else {}),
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
        sources=f"{RES}/glare_sources.csv",
        map=report(f"{RES}/glare_sources.png", caption="../report/glare_sources.rst",
                   category="Glare", labels={"figure": "Where the glare sources lie"}),
    params:
        stage=GLARE_STAGE,
        size=GLARE_SIZE,
        forward=RUN.azimuth,
        viewpoint=VP,
        title=f"{SCENE.name}: glare by gaze direction (stage {GLARE_STAGE}, evalglare)",
        map_title=f"{SCENE.name}: the glare sources evalglare found, by gaze direction "
                  f"(stage {GLARE_STAGE})",
    log:
        f"{RES}/logs/glare_table.log",
    script:
        "../scripts/rule_glare_table.py"


rule glare:
    input:
        GLARE_OUTPUTS,
    localrule: True
