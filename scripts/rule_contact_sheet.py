"""Rule script: the study-area contact sheet (the paper's Figure 8, rule contact_sheet)
or one stage's preview (rule stage_preview), displayed against the reference's white
(radpano/figures.py: the display mapping, the study areas).

input: reference, and picture (a preview) or stages; params (contact sheet): stages,
areas, zoom; output: the PNG; log: the display white.
"""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import figures, hdrio  # noqa: E402


def run(sm) -> None:
    env = dict(os.environ)
    ref = hdrio.read_cd(sm.input.reference, env)
    lw = figures.white(ref)
    if sm.rule == "stage_preview":
        figures.preview(hdrio.read_cd(sm.input.picture, env), lw, sm.output[0])
    else:
        pics = {s: hdrio.read_cd(p, env) for s, p in zip(sm.params.stages, sm.input.stages)}
        pics["reference"] = ref
        figures.contact_sheet(pics, dict(sm.params.areas), int(sm.params.zoom), lw,
                              sm.output[0])
    Path(sm.log[0]).write_text(f"display white {lw:.4g} cd/m2\n")


if "snakemake" in globals():
    run(snakemake)  # noqa: F821
