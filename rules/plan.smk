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
    output:
        f"{RES}/plan.json",
    params:
        files=SCENE.files,
        scene_dir=scene_folder,
        viewpoint=SCENE.viewpoint,
        mode=config["plan"]["mode"],
        target_accuracy=config["plan"]["target_accuracy"],
        max_bounces=config["plan"]["max_bounces"],
        photon_map=config["plan"]["photon_map"],
        base=config["plan"]["base"],
        user=config["rtrace"],
        model=SCENE.plan_model(),
    log:
        f"{RES}/logs/plan.log",
    priority: 100
    script:
        "../scripts/rule_plan.py"
