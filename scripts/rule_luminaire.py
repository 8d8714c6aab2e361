"""Rule script: the scene's luminaires via ies2rad (colour from the CCT), placed by xform.

input: ies, calibration (optional JSON with k); params: cct_k, positions; output: rad
(the placed luminaires), lum/dat (ies2rad's own output).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano.cct import cct_to_rgb  # noqa: E402


def make_luminaires(ies: str, cct_k: float, positions: list[list[float]], prefix: str,
                    multiplier: float, out_rad: str, log) -> None:
    r, g, b = cct_to_rgb(cct_k)
    # -t default: no lamp-type lookup (it would only print "no lamp type"); the colour
    # from -c has unit luminance, since ies2rad uses it as given
    cmd = ["ies2rad", "-dm", "-t", "default", "-c", f"{r:.6f}", f"{g:.6f}", f"{b:.6f}", "-m", f"{multiplier:.9g}",
           "-o", prefix, ies]
    print(" ".join(cmd), file=log, flush=True)
    subprocess.run(cmd, check=True, stderr=log, env=os.environ)
    placed = []
    for x, y, z in positions:
        # each instance repeats the luminaire's brightdata/light with its own transform;
        # Radiance binds a surface to the latest definition of its modifier, so the
        # repeated names are correct and oconv accepts them silently
        xcmd = ["xform", "-t", str(x), str(y), str(z), f"{prefix}.rad"]
        print(" ".join(xcmd), file=log, flush=True)
        placed.append(subprocess.run(xcmd, check=True, capture_output=True, text=True,
                                     env=os.environ).stdout)
    Path(out_rad).write_text("".join(placed))


def no_luminaire(out_rad: str, lum: str, dat: str, log) -> None:
    """A scene whose own files hold every source: empty luminaire files (comments only)."""
    note = "# no luminaire in this scene's description: its files hold every light source\n"
    for f in (out_rad, lum, dat):
        Path(f).write_text(note)
    print(note.strip(), file=log)


def main(sm) -> None:
    k = 1.0
    if sm.input.get("calibration"):
        k = float(json.loads(Path(sm.input.calibration).read_text())["k"])
    with open(sm.log[0], "w") as log:
        if not sm.input.get("ies"):
            no_luminaire(sm.output.rad, sm.output.lum, sm.output.dat, log)
            return
        prefix = str(sm.output.lum)[: -len(".rad")]     # ies2rad writes <prefix>.rad/.dat
        make_luminaires(sm.input.ies, sm.params.cct_k, sm.params.positions, prefix, k,
                        sm.output.rad, log)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
