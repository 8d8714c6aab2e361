"""Rule script: a stage picture as linear OpenEXR, EXPOSURE undone (radpano/exr.py)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano.exr import export  # noqa: E402

if "snakemake" in globals():
    export(snakemake.input[0], snakemake.output[0])  # noqa: F821
