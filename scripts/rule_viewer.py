"""Rule script: the headset viewer folder (radpano.viewer.build), after `npm ci` if needed."""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import viewer  # noqa: E402

if "snakemake" in globals():
    smk = snakemake  # noqa: F821
    try:
        modules = viewer.ensure_node_modules()
    except viewer.NpmMissing as exc:
        Path(smk.log[0]).write_text(f"viewer: {exc}\n")
        sys.exit(f"viewer: {exc}")
    stages = {s: Path(p) for s, p in zip(smk.params.stages, smk.input.stages)}
    lighting = smk.params.lighting
    if lighting:
        lighting = {**lighting,
                    "groups": [{**g, "picture": Path(g["picture"])} for g in lighting["groups"]],
                    "presets": [{**p, "device_png": Path(p["device_png"]),
                                 "linear": Path(p["linear"])} for p in lighting["presets"]]}
    viewer.build(Path(smk.output[0]), stages, Path(smk.input.device_png),
                 smk.params.source_stage, smk.params.gamma, smk.params.title, dict(os.environ),
                 modules, float(smk.params.forward), lighting=lighting or None,
                 skies=list(smk.params.skies) or None, sky=smk.params.sky,
                 glare=Path(smk.input.glare) if "glare" in smk.input.keys() else None)
    Path(smk.log[0]).write_text(f"viewer: {smk.output[0]} ({', '.join(['T', *stages])})\n")
