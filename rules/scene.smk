# Scene preparation: luminaires from the IES file (nominal, then calibrated), octrees,
# and the in-situ calibration of the luminaire flux against the measured points.
# A scene without a `luminaire:` (its own files hold every source) gets an empty
# luminaire file and no flux factor (k = 1); so does a scene without `points:` (nothing to
# fit to), and points without measured luminances are traced, not fitted.

LUM = SCENE.luminaire


rule sky:
    # config sky (radpano/sky.py): gensky's or gendaylit's sun, sky and ground, the sun where
    # radpano.solar puts it; sky.json says what it is (provenance.json records it)
    output:
        rad=f"{RES}/scene/sky.rad",
        json=f"{RES}/sky.json",
    params:
        text=SKY_TEXT,
        doc=skylib.describe(SKY) if SKY else None,
    log:
        f"{RES}/logs/sky.log",
    localrule: True
    script:
        "../scripts/rule_sky.py"


rule luminaires:
    input:
        unpack(calibration_input),
        **({"ies": f"{SCENE.dir}/{LUM.ies}"} if LUM else {}),
    output:
        rad=f"{RES}/scene/luminaires_{{variant}}.rad",
        lum=f"{RES}/scene/luminaire_{{variant}}.rad",
        dat=f"{RES}/scene/luminaire_{{variant}}.dat",
    wildcard_constraints:
        variant="nominal|calibrated",
    params:
        cct_k=LUM.cct_k if LUM else None,
        positions=LUM.positions if LUM else [],
        lit=list(GROUP.positions) if GROUP else None,   # a light group's: its own
    log:
        f"{RES}/logs/luminaires_{{variant}}.log",
    script:
        "../scripts/rule_luminaire.py"


rule octree:
    # nominal_visible: the nominal octree with its suns and small lamps in view (the guard
    # rails and their samples, rules/suns.smk); the others hide them from view rays (SUNS,
    # LAMP_KEYS)
    input:
        lum=lambda w_: f"{RES}/scene/luminaires_{w_.variant.split('_')[0]}.rad",
        scene=SCENE.paths,
        **({"sky": SKY_FILE} if SKY else {}),
    output:
        f"{RES}/scene/{{variant}}.oct",
    wildcard_constraints:
        variant="nominal|calibrated|nominal_visible|calibrated_visible",
    log:
        f"{RES}/logs/octree_{{variant}}.log",
    params:
        scene_dir=scene_folder,
        files=SCENE.files,
        dark=lightgroups.dark_modifiers(GROUP, LIGHT.sources) if GROUP else [],
        hide=lambda w_: [] if w_.variant.endswith("_visible") else SUNS,
        hide_surfaces=lambda w_: [] if w_.variant.endswith("_visible") else LAMP_KEYS,
    script:
        # from the scene's folder, so inline commands and file names in it resolve there;
        # -f freezes the scene into the octree (rtrace then never re-reads scene files).
        # oconv's command line goes into the octree's header and on into every picture: the
        # scene's files by their names in its folder, the luminaires on standard input, so
        # it names no absolute path (the same bytes in any working directory or checkout).
        # Every file the scene names is checked first (radpano/octree.py, scenefiles.py);
        # names relative to the model's folder ('./pics/x.hdr') are made absolute.
        "../scripts/rule_octree.py"


rule scene_check:
    # the guard rails before any render (radpano/guards.py): no light source, a viewpoint
    # inside a closed object (errors); outside a .rif's interior ZONE, a sun in view
    # (warnings, printed and kept in scene_check.json)
    input:
        oct=f"{RES}/scene/{SEEN_OCTREE}.oct",
        plan=PLAN,
    output:
        f"{RES}/scene_check.json",
    params:
        viewpoint=SCENE.viewpoint,
        zone=SCENE.zone,
        rtrace=lambda w_, input: planner.plan_options(input.plan, "none"),
    log:
        f"{RES}/logs/scene_check.log",
    script:
        "../scripts/rule_scene_check.py"


rule calibrate:
    # without the scene's own points (measured luminances) nothing is fitted: k = 1
    input:
        oct=f"{RES}/scene/nominal.oct",
        check=f"{RES}/scene_check.json",
        **({"points": POINTS} if SCENE.points else {}),
        plan=PLAN,
        # the nominal photon map only where points are traced (a scene without points
        # traces nothing here: k = 1)
        **({"pmap": pmap_of("nominal")} if SCENE.points else {}),
    output:
        json=f"{RES}/calibration.json",
        csv=f"{RES}/calibration.csv",
    params:
        viewpoint=SCENE.viewpoint,
        rtrace=plan_list if SCENE.points else (
            lambda w_, input: planner.plan_options(input.plan, "none")),
        samples=config["calibration"]["samples"],
        enabled=config["calibration"]["enabled"] and LUM is not None and bool(SCENE.points),
        reason=(None if LUM and SCENE.points else
                "the scene has no reference points: nothing calibrated, k = 1"
                if not SCENE.points else "the scene has no luminaire: no flux factor to fit"),
    log:
        f"{RES}/logs/calibrate.log",
    benchmark:
        f"{RES}/benchmarks/calibrate.tsv"
    script:
        "../scripts/rule_calibrate.py"
