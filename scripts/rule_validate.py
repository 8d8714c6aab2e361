"""Rule script: stage V for one stage picture (radpano/validation.py write_table, check):
the model (traced points against the measured ones) and the picture (each point's pixel
against the luminance traced over the stage's footprint)."""
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import points as pts  # noqa: E402
from radpano import validation  # noqa: E402
from radpano import poles  # noqa: E402


def message(stage: str, s: dict) -> str:
    """One line: what the stage's table says."""
    n = len(s["points"])
    model = ("nothing measured" if s["rmse_traced"] is None else
             f"model RMSE {s['rmse_traced']:.2f} cd/m2 (traced, limit {s['max_rmse']})")
    pic = "" if s["rmse"] is None else f"; picture RMSE {s['rmse']:.2f} cd/m2 vs measured"
    agree = n - len(s["disagree"])
    rel = "" if s["relative_rms"] is None else f", relative RMS {s['relative_rms']:.1%}"
    return (f"stage {stage}: {model}{pic}; {agree} of {n} point(s) agree with their "
            f"footprint traces{rel}")


def run(sm) -> None:
    env = dict(os.environ)
    plist = pts.load_points(Path(sm.input.points))
    measured = {p.name: p.measured for p in plist}
    v = sm.params.view
    image = pts.image_luminance(Path(sm.input.picture), plist, sm.params.viewpoint, v["ipd"],
                                v["ex"], v["ez"], env, eye="left",
                                azimuth_deg=float(sm.params.azimuth),
                                pole=poles.pole_range(v))
    traced = json.loads(Path(sm.input.traced).read_text())
    fps = json.loads(Path(sm.input.footprints).read_text())["stages"][sm.params.stage]
    summary = validation.write_table(Path(sm.output.csv), Path(sm.output.json),
                                     sm.params.stage, measured, image, traced, fps,
                                     sm.params.max_rmse, sm.params.floor, sm.params.sigmas,
                                     picture=str(sm.input.picture))
    msg = message(sm.params.stage, summary)
    with open(sm.log[0], "w") as log:
        print(Path(sm.output.csv).read_text() + msg, file=log)
    print(msg, file=sys.stderr)
    try:
        validation.check(summary)
    except validation.ValidationFailed as exc:
        for out in (sm.output.csv, sm.output.json):
            Path(out).unlink(missing_ok=True)
        sys.exit(str(exc))


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
