# Stage V: luminance at the reference points per stage, RMSE against measured, checked;
# then one summary across the stages, which also checks they share one lighting solution.
# A scene without points gets sample points: directions round the viewpoint where the
# scene is flat, each at the distance its ray hits (sample_points.csv, nothing measured),
# and each stage is checked against direct traces of them.


rule sample_points:
    input:
        oct=f"{RES}/scene/calibrated.oct",
        plan=PLAN,
        pmap=pmap_of("calibrated"),
    output:
        f"{RES}/sample_points.csv",
    params:
        viewpoint=SC["viewpoint"],
        rtrace=plan_list,
        grid=config["validation"]["sample_grid"],
        flat=config["validation"]["sample_flatness"],
        size=[W, H],               # pixel centres of the output, flat over a pixel round them
        azimuth=AZIMUTH,
    log:
        f"{RES}/logs/sample_points.log",
    script:
        "../scripts/rule_sample_points.py"


rule trace_points:
    input:
        oct=f"{RES}/scene/calibrated.oct",
        points=POINTS,
        plan=PLAN,
        pmap=pmap_of("calibrated"),
    output:
        f"{RES}/points_traced.json",
    params:
        viewpoint=SC["viewpoint"],
        rtrace=plan_list,
        samples=config["calibration"]["samples"],
    log:
        f"{RES}/logs/trace_points.log",
    script:
        "../scripts/rule_trace_points.py"


rule validate:
    input:
        picture=f"{RES}/{{stage}}.hdr",
        traced=f"{RES}/points_traced.json",
        points=POINTS,
    output:
        csv=f"{RES}/validation_{{stage}}.csv",
        json=f"{RES}/validation_{{stage}}.json",
    wildcard_constraints:
        stage="[A-F]",
    params:
        stage="{stage}",
        viewpoint=SC["viewpoint"],
        view=VIEW,
        azimuth=AZIMUTH,
        max_rmse=config["validation"]["max_rmse"],
        max_relative=config["validation"]["max_relative"],
    log:
        f"{RES}/logs/validate_{{stage}}.log",
    script:
        "../scripts/rule_validate.py"


rule validation_summary:
    input:
        expand(f"{RES}/validation_{{stage}}.json", stage=STAGES),
    output:
        f"{RES}/validation.csv",
    params:
        spread=config["validation"]["stage_spread"],
    log:
        f"{RES}/logs/validation_summary.log",
    script:
        "../scripts/rule_validation_summary.py"
