# The simulation plan: the rtrace options the scene calls for, each with a reason
# (radpano/plan.py). Render rules read them with plan.plan_options(f"{RES}/plan.json").
#
# Input is the nominal luminaire file: the calibrated one differs only in its flux
# multiplier, which changes no decision, and depending on it would keep the calibration
# (which traces with the same options) from using the plan.


rule plan:
    input:
        scene=SCENE.paths,
        lum=f"{RES}/scene/luminaires_nominal.rad",
        oct=f"{RES}/scene/nominal.oct",      # the region the viewpoint sees
        **({"sky": SKY_FILE} if SKY else {}),
    output:
        f"{RES}/plan.json",
    params:
        files=SCENE.files,
        scene_dir=scene_folder,
        viewpoint=SCENE.viewpoint,
        model=SCENE.plan_model(),
        plan=config["plan"],
        rtrace=config["rtrace"],       # the user's options: they win
        # the suns and small lamps hidden from the renders and added to the stages
        # (rules/common.smk SUNS, LAMPS; rules/suns.smk)
        conserved={"suns": SUNS, "max_pixels": config["small_lamps"]["max_pixels"],
                   "lamps": [{"surface": x.surface, "material": x.material,
                              "angle_deg": round(math.degrees(x.angle_rad), 4)}
                             for x in LAMPS]},
    log:
        f"{RES}/logs/plan.log",
    priority: 100
    script:
        "../scripts/rule_plan.py"
