"""Rule script: a stage picture as linear OpenEXR, EXPOSURE undone (absolute radiance)."""
import os
import re
import sys
from pathlib import Path

import OpenImageIO as oiio

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import hdrio  # noqa: E402


def capdate(path: Path) -> str | None:
    """The last CAPDATE= of a Radiance picture's header ("YYYY:MM:DD HH:MM:SS"), or None."""
    with open(path, "rb") as f:
        head = f.read(1 << 20).split(b"\n\n", 1)[0].decode("latin-1")
    dates = re.findall(r"^CAPDATE=\s*(\d{4}:\d\d:\d\d \d\d:\d\d:\d\d)\s*$", head, re.M)
    return dates[-1] if dates else None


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
    # the picture's own date (its CAPDATE, SOURCE_DATE_EPOCH's in the workflow), not the
    # clock's: the same picture gives the same bytes
    date = capdate(Path(src))
    if date:
        spec.attribute("DateTime", date)
    out = oiio.ImageOutput.create(dst)
    if out is None or not out.open(dst, spec) or not out.write_image(pixels):
        raise RuntimeError(f"export_exr: cannot write {dst}: {oiio.geterror()}")
    out.close()


if "snakemake" in globals():
    export(snakemake.input[0], snakemake.output[0])  # noqa: F821
