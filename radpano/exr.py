"""A Radiance picture as linear OpenEXR, EXPOSURE undone (absolute radiance).

Contract: `export` decodes the picture with Radiance's pvalue (channel =
(m + 0.5)·2^(E−136); OpenImageIO's .hdr reader leaves out the + 0.5, a bias of up to
0.4 % per pixel), divides by the header's EXPOSURE and writes float32 RGB, zip
compressed, dated by the picture's own CAPDATE (not the clock: the same picture gives
the same bytes). A picture it cannot write raises RuntimeError naming the file.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

from radpano import hdrio


def capdate(path: Path) -> str | None:
    """The last CAPDATE= of a Radiance picture's header ("YYYY:MM:DD HH:MM:SS"), or None."""
    with open(path, "rb") as f:
        head = f.read(1 << 20).split(b"\n\n", 1)[0].decode("latin-1")
    dates = re.findall(r"^CAPDATE=\s*(\d{4}:\d\d:\d\d \d\d:\d\d:\d\d)\s*$", head, re.M)
    return dates[-1] if dates else None


def export(src: str, dst: str) -> None:
    """src (a Radiance picture) as the OpenEXR dst."""
    import OpenImageIO as oiio

    env = dict(os.environ)
    exposure = hdrio.header_info(Path(src), env)["exposure"]
    pixels = (hdrio.read_with_pvalue(Path(src), env) / exposure).astype("float32")
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 3, oiio.FLOAT)
    spec.attribute("compression", "zip")
    spec.attribute("Software", "radpano export_exr (from %s, EXPOSURE %.6g undone)"
                   % (Path(src).name, exposure))
    date = capdate(Path(src))
    if date:
        spec.attribute("DateTime", date)
    out = oiio.ImageOutput.create(dst)
    if out is None or not out.open(dst, spec) or not out.write_image(pixels):
        raise RuntimeError(f"export_exr: cannot write {dst}: {oiio.geterror()}")
    out.close()
