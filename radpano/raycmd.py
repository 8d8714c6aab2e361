"""The ray commands of a picture's rows and how its rows are cut: render tiles, and the
overture's bands among its processes. Nothing here runs a command; the rules do."""
from __future__ import annotations

from typing import Any

from radpano import poles


def ray_command(raygen: str, tools: str, w: int, h: int, y0: int, y1: int, jitter: float,
                vp: list[float], view: dict[str, Any], seed: int,
                azimuth: float = 0.0, pole: poles.Pole = None) -> tuple[str, str]:
    """The shell command of the rays for rows y0..y1-1 of a w x h stereo picture from vp,
    and their format letter for rtrace's -f option (f: binary float, a: text).

    raygen "eqrays": build/bin/eqrays (jittered: -j, -seed); "cal": Radiance's reference
    path, cnt | rcalc with view360stereo.cal (jittered: the paper's equation (1), in
    cal/view360stereo_jitter.cal), rcalc's `cond` keeping the tile's rows. A forward
    azimuth other than 0 (+X) turns the panorama about Z on both: eqrays' -az, the cal
    files' azimuth redefined with AZ0 added (the same double operations, so eqrays -compat
    -az gives the cal's rays exactly); with 0 the commands are as they always were. A pole
    merge (view.pole_merge, radpano/poles.py): eqrays' -pole, the cal files' EY redefined
    as that times FADE (eqrays -compat -pole gives the same rays)."""
    if raygen == "eqrays":
        az = f" -az {azimuth:.17g}" if azimuth else ""
        cmd = (f"{tools}/eqrays -x {w} -y {h} -vp {vp[0]} {vp[1]} {vp[2]}{az} "
               f"-ipd {view['ipd']} -ex {view['ex']} -ez {view['ez']} -rows {y0} {y1}"
               f"{poles.eqrays_option(pole)}")
        jit = f" -j {jitter} -seed {seed}" if jitter else ""
        return f"{cmd}{jit} -ff", "f"
    cal = "view360stereo_jitter.cal" if jitter else "view360stereo.cal"
    e = (f"XD:{w};YD:{h};X:{vp[0]};Y:{vp[1]};Z:{vp[2]};"
         f"IPD:{view['ipd']};EX:{view['ex']};EZ:{view['ez']}")
    if jitter:
        e += f";J:{jitter / 2}"
    if azimuth:
        e += f";AZ0:{azimuth:.17g}*PI/180;{'az' if jitter else 'azimut'}=2*PI/XD*px+AZ0"
    e += poles.cal_expressions(pole, "alt" if jitter else "altitude")
    if (y0, y1) != (0, h):
        e += f";cond=if($1-{y0}+.5,{y1}-.5-$1,-1)"
    return f"cnt {h} {w} | rcalc -f {cal} -e '{e}'", "a"


def tile_ranges(height: int, tiles: int) -> list[tuple[int, int]]:
    """Contiguous row ranges [y0, y1) covering 0..height, as equal as possible."""
    n = max(1, min(tiles, height))
    edges = [round(i * height / n) for i in range(n + 1)]
    return list(zip(edges[:-1], edges[1:]))


def overture_parts(height: int, parts: int, bands: int = 4) -> list[list[tuple[int, int]]]:
    """The overture's rows split among `parts` rtrace processes: each eye's rows (the top
    and bottom halves of the over-under picture) cut into `bands` x parts bands, band b of
    either eye to part b mod parts, so each part sees the same bands from both eyes (their
    surfaces' ambient values shared within it) and a spread of the sphere (the parts'
    costs alike). Fewer parts where an eye has fewer rows than parts. Row ranges [y0, y1)."""
    eye = height // 2
    n = max(1, min(parts, eye))
    cuts = tile_ranges(eye, n * bands)
    out: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for offset in (0, eye):
        for b, (y0, y1) in enumerate(cuts):
            out[b % n].append((offset + y0, offset + y1))
    return out
