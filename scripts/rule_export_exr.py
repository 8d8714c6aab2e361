"""Rule script: a stage picture as linear OpenEXR, EXPOSURE undone (absolute radiance)."""
import os
import sys
from pathlib import Path

import OpenImageIO as oiio

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hdrio  # noqa: E402


def export(src: str, dst: str) -> None:
    env = dict(os.environ)
    exposure = hdrio.header_info(Path(src), env)["exposure"]
    # decoded by Radiance's pvalue: channel = (m + 0.5)·2^(E−136). (OpenImageIO's .hdr
    # reader leaves out the + 0.5, a bias of up to 0.4 % per pixel.)
    pixels = (hdrio.read_with_pvalue(Path(src), env) / exposure).astype("float32")
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 3, oiio.FLOAT)
    spec.attribute("compression", "zip")
    spec.attribute("Software", "radpano export_exr (from %s, EXPOSURE %.6g undone)"
                   % (Path(src).name, exposure))
    out = oiio.ImageOutput.create(dst)
    if out is None or not out.open(dst, spec) or not out.write_image(pixels):
        raise RuntimeError(f"export_exr: cannot write {dst}: {oiio.geterror()}")
    out.close()


if "snakemake" in globals():
    export(snakemake.input[0], snakemake.output[0])  # noqa: F821
