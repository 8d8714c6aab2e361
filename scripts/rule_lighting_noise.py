"""Rule script: lighting_noise.json — the photon map's own noise in a picture beside E's
anti-aliasing error (radpano/photon_noise.py).

input: oct, plan, pmap, reference, e; params: size, rays, fmt (the ray command), seed,
flat_fraction; output: the JSON; log: the same on one line.
"""

import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import photon_noise  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    p = sm.params
    result = photon_noise.measure(sm.input.plan, sm.input.oct, sm.input.pmap,
                                  sm.input.reference, sm.input.e, p.size, p.rays, p.fmt,
                                  p.seed, p.flat_fraction, str(Path(sm.output[0]).parent),
                                  dict(os.environ))
    Path(sm.output[0]).write_text(json.dumps(result, indent=2) + "\n")
    with open(sm.log[0], "w") as log:
        print(json.dumps(result), file=log)
