# The headset viewer (issue 17): results/<scene>/viewer/, a static WebXR page that shows the
# over-under panorama in a headset (stage T by default, any of config run.viewer_stages), the simulated
# luminance under a reticle and in false colour. It only reads the stages and stage T's PNG.
# The page's libraries are npm packages pinned in viewer/package-lock.json: the script runs
# `npm ci` in viewer/ the first time (as the Makefile does), so it runs where snakemake
# runs (the registry may be out of a cluster node's reach). Serve it: bin/serve, make view.


rule viewer_page:
    input:
        stages=expand(f"{RES}/{{stage}}.hdr", stage=VIEWER_STAGES),
        device_png=f"{RES}/{FINAL}_{RUN.device}.png",
        page=[str(BASE / "viewer" / f) for f in
              ("index.html", "viewer.js", "package.json", "package-lock.json")],
    output:
        directory(VIEWER_DIR),
    params:
        stages=VIEWER_STAGES,
        source_stage=FINAL,        # stage T is it tone-mapped (rules/tonemap.smk)
        gamma=RUN.device_profile["gamma"],
        title=f"{SCENE.name} · {RUN.device_profile['name']}",
        forward=RUN.azimuth,       # the scene azimuth the centre column faces
    localrule: True                # bookkeeping: where snakemake runs
    log:
        f"{RES}/logs/viewer.log",
    script:
        "../scripts/rule_viewer.py"
