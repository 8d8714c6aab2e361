"""Stage F in the workflow (rules/adaptive.smk) on a tiny office: with every pixel marked it
is stage E; its tiles give the single run's picture; its passes list only new subpixels.

With direct light only and every source tested (-ab 0 -dt 0) a pixel is a pure function of
its ray (tests/test_stages.py::test_tiles_assemble_to_the_single_run_picture), so F's
samples are D's render's pixels exactly and the comparisons can be bit for bit. (With
ambient bounces each tile's cache grows with the rays it traced before: F traces fewer, so
its samples differ from D's by that noise; F determinism with bounces:
test_resume.py::test_two_directories_give_the_same_bytes, F included.)
"""
from __future__ import annotations

import numpy as np
import pytest

from radpano import hdrio
from wfutil import merged, run_ok

pytestmark = pytest.mark.workflow

RES = "results/office"
DIRECT = {"rtrace": {"ab": 0, "dt": 0}, "calibration": {"enabled": False, "samples": 1}}
F_ALL = {"threshold": 1e-6, "encoding": "pu", "max_passes": 1, "dilation": 64,
         "geometry": True, "geometry_score": 4, "solid_angle": False}


def stages(F: dict) -> dict:
    return {"C": {"factor": 2, "radius": 0.6}, "D": {"factor": 3, "radius": 0.6},
            "E": {"factor": 3, "radius": 0.55}, "F": F}


@pytest.fixture(scope="module")
def all_marked(tmp_path_factory):
    cfg = merged(**DIRECT, stages=stages(F_ALL))
    return run_ok(tmp_path_factory.mktemp("fall"), cfg, f"{RES}/E.hdr", f"{RES}/F.hdr")


def test_every_pixel_marked_is_stage_e_bit_for_bit(all_marked, rad_env):
    res = all_marked / RES
    listed = sum(len((res / f"F/t1e-06/pass{k}.list").read_text().splitlines())
                 for k in range(2))
    assert listed == 9 * 32 * 32                       # all of D's rays, each once
    f = hdrio.read_with_pvalue(res / "F.hdr", rad_env)
    e = hdrio.read_with_pvalue(res / "E.hdr", rad_env)
    np.testing.assert_array_equal(f, e)


def test_tiles_give_the_single_run(all_marked, tmp_path, rad_env):
    cfg = merged(**DIRECT, stages=stages({**F_ALL, "threshold": 64, "dilation": 0,
                                          "geometry": False, "max_passes": 2}), tiles=1)
    one = run_ok(tmp_path / "one", cfg, f"{RES}/F.hdr")
    four = run_ok(tmp_path / "four", {**cfg, "tiles": 4}, f"{RES}/F.hdr")
    a = hdrio.read_with_pvalue(one / RES / "F.hdr", rad_env)
    b = hdrio.read_with_pvalue(four / RES / "F.hdr", rad_env)
    np.testing.assert_array_equal(a, b)
    # the passes: pass 0 one subpixel per pixel, then only subpixels never traced before
    seen: set[str] = set()
    for k in range(3):
        lines = (four / RES / f"F/t64/pass{k}.list").read_text().splitlines()
        assert len(lines) == len(set(lines)) and not seen & set(lines), k
        if k == 0:
            assert len(lines) == 32 * 32
        seen |= set(lines)
    rays = int((four / RES / "F/t64/rays.txt").read_text())
    assert rays == len(seen) and 32 * 32 < rays < 9 * 32 * 32
    # a refined pixel gets all its 9 subpixels, an unrefined one keeps its first: the
    # count is exactly 32 x 32 + 8 per refined pixel (a pass tracing part of a pixel's
    # window, or a pixel twice, breaks it)
    per_pixel: dict[tuple[int, int], int] = {}
    for line in seen:
        r, c = map(int, line.split())
        per_pixel[(r // 3, c // 3)] = per_pixel.get((r // 3, c // 3), 0) + 1
    assert len(per_pixel) == 32 * 32 and set(per_pixel.values()) <= {1, 9}
    refined = sum(1 for n in per_pixel.values() if n == 9)
    assert rays == 32 * 32 + 8 * refined and refined > 0
