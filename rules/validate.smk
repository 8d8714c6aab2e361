# Stage V: luminance at the reference points per stage, RMSE against measured, checked;
# then one summary across the stages, which also checks they share one lighting solution.


rule trace_points:
    input:
        oct=f"{RES}/scene/calibrated.oct",
        points=f"{SC['dir']}/{SC['points']}",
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
        points=f"{SC['dir']}/{SC['points']}",
    output:
        csv=f"{RES}/validation_{{stage}}.csv",
        json=f"{RES}/validation_{{stage}}.json",
    wildcard_constraints:
        stage="[A-F]",
    params:
        stage="{stage}",
        viewpoint=SC["viewpoint"],
        view=VIEW,
        max_rmse=config["validation"]["max_rmse"],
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
