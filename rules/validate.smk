# Stage V: luminance at the reference points per stage, RMSE against measured, checked.


rule validate:
    input:
        picture=f"{RES}/{{stage}}.hdr",
        oct=f"{RES}/scene/calibrated.oct",
        points=f"{SC['dir']}/{SC['points']}",
    output:
        csv=f"{RES}/validation_{{stage}}.csv",
        json=f"{RES}/validation_{{stage}}.json",
    wildcard_constraints:
        stage="[A-E]",
    params:
        stage="{stage}",
        viewpoint=SC["viewpoint"],
        view=VIEW,
        rtrace=RTRACE,
        samples=config["calibration"]["samples"],
        max_rmse=config["validation"]["max_rmse"],
    log:
        f"{RES}/logs/validate_{{stage}}.log",
    script:
        "../scripts/rule_validate.py"
