"""Rule script: fit one global luminaire flux factor to the measured reference points
(radpano/calibration.py).

input: oct (lit by the nominal IES file), points, plan; params: viewpoint, rtrace,
samples, enabled, reason (optional); output: json, csv; log: k and the RMSE.
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import calibration, rulerun  # noqa: E402

def main(sm) -> None:
    p = sm.params
    with open(sm.log[0], "w") as log:
        r = calibration.calibrate(sm.input.oct, sm.input.get("points"), p.viewpoint, p.rtrace,
                                  p.samples, p.enabled, sm.output.json, sm.output.csv,
                                  p.get("reason"),
                                  json.loads(Path(sm.input.plan).read_text()).get("lighting"))
        print(calibration.summary(r), file=log)


if "snakemake" in globals():
    rulerun.run(lambda: main(snakemake), "calibration")  # noqa: F821
