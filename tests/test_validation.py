"""Stage V's arithmetic and the reference-point geometry."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from radpano import points as pts
from radpano import validation
from conftest import run


def test_rmse_of_the_papers_table_is_15_65():
    names = sorted(validation.PAPER_MEASURED)
    m = [validation.PAPER_MEASURED[n] for n in names]
    s = [validation.PAPER_SIMULATED[n] for n in names]
    assert round(validation.rmse(m, s), 2) == 15.65


def test_rmse_basics():
    assert validation.rmse([1, 2, 3], [1, 2, 3]) == 0
    assert validation.rmse([0, 0], [3, 4]) == pytest.approx(math.sqrt(12.5))
    with pytest.raises(ValueError):
        validation.rmse([1], [1, 2])
    with pytest.raises(ValueError):
        validation.rmse([], [])


def test_flux_factor_recovers_a_scale_and_minimises():
    s = [10.0, 20.0, 5.0, 40.0]
    assert validation.fit_flux_factor([3 * v for v in s], s) == pytest.approx(3)
    m = [12.0, 15.0, 9.0, 41.0]
    k = validation.fit_flux_factor(m, s)
    best = validation.rmse(m, [k * v for v in s])
    for dk in (-1e-3, 1e-3):                      # any other factor does worse
        assert validation.rmse(m, [(k + dk) * v for v in s]) > best
    with pytest.raises(ValueError, match="does not light"):
        validation.fit_flux_factor([1, 2], [0, 0])


def flat(values: dict[str, float], rel: float = 0.01) -> dict[str, dict[str, float]]:
    """Footprints traced flat round each value (spread rel), 64 rays, 17 a pixel."""
    return {n: {"mean": v, "std": rel * v, "min": v * (1 - 2 * rel), "max": v * (1 + 2 * rel),
                "samples": 64, "n_eff": 17.0} for n, v in values.items()}


def test_table_and_threshold(tmp_path):
    """The model's check is the traced points' RMSE against the measured (the paper's
    table: 15.65 cd/m²), whatever the picture; the picture's RMSE is reported."""
    meas = dict(validation.PAPER_MEASURED)
    sim = dict(validation.PAPER_SIMULATED)
    csv_p, json_p = tmp_path / "v.csv", tmp_path / "v.json"
    summary = validation.write_table(csv_p, json_p, "A", meas, sim, sim, flat(sim), 16,
                                     0.03, 4, "results/x/A.hdr")
    doc = json.loads(json_p.read_text())
    assert summary["passed"] and doc["rmse_traced"] == pytest.approx(15.645, abs=1e-3)
    assert doc["rmse"] == pytest.approx(15.645, abs=1e-3) and doc["picture"] == "results/x/A.hdr"
    lines = csv_p.read_text().splitlines()
    assert lines[0] == "point,measured,traced,footprint,footprint_std,simulated,difference," \
                       "limit,agrees"
    assert lines[1] == "A,112.00,87.20,87.20,0.87,87.20,0.00,2.62,yes"
    validation.check(summary)
    failing = validation.write_table(csv_p, json_p, "A", meas, sim, sim, flat(sim), 15,
                                     0.03, 4)
    with pytest.raises(validation.ValidationFailed,
                       match="the model's luminances traced at the points: RMSE 15.65 cd/m² "
                             "exceeds validation.max_rmse = 15 cd/m²"):
        validation.check(failing)
    # a picture 5 % off its footprints at a point fails there, naming it and its values
    off = dict(sim, C=sim["C"] * 1.05)
    bad = validation.write_table(csv_p, json_p, "B", meas, off, sim, flat(sim), 16, 0.03, 4)
    assert bad["model_passed"] and bad["disagree"] == ["C"]
    with pytest.raises(validation.ValidationFailed, match=r"stage B: point C: the pixel reads "
                                                          r"134 cd/m² .* is 128 ± 1.3"):
        validation.check(bad)


def test_spot_directions():
    d = np.array([1.0, 2.0, -0.5])
    dirs = pts.spot_directions(d, 0.5, 16)
    assert dirs.shape == (16, 3)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1)
    cosang = dirs @ (d / np.linalg.norm(d))
    assert cosang.min() >= math.cos(math.radians(0.5)) - 1e-12
    assert np.degrees(np.arccos(np.clip(cosang, -1, 1))).max() > 0.3   # really spread
    np.testing.assert_allclose(pts.spot_directions(d, 0.5, 1)[0], d / np.linalg.norm(d))


@pytest.mark.parametrize("ipd,ex,ez", [(0.06, 0, 0), (0.065, 0.05, 0.1)])
def test_eye_pixel_inverts_view360stereo(rad_env, ipd, ex, ez):
    """A point placed on the ray of a known pixel (rays from cnt | rcalc) maps back to it."""
    w, h = 24, 16
    vp = (1.0, 2.0, 1.2)
    e = f"XD:{w};YD:{h};X:{vp[0]};Y:{vp[1]};Z:{vp[2]};IPD:{ipd};EX:{ex};EZ:{ez}"
    cnt = run(["cnt", str(h), str(w)], env=rad_env).stdout
    rays = np.loadtxt(run(["rcalc", "-f", "view360stereo.cal", "-e", e], env=rad_env,
                          input=cnt).stdout.decode().splitlines())
    for r in (0, 3, 5, 7, 9, 12, 15):
        if r == h // 2:
            continue  # view360stereo renders row H/2 from the wrong eye
        for c in (0, 5, 11, 12, 23):
            o, d = rays[r * w + c, :3], rays[r * w + c, 3:]
            p = o + 2.5 * d / np.linalg.norm(d)
            eye = "left" if r < h // 2 else "right"
            assert pts.eye_pixel(tuple(p), vp, w, h, ipd, ex, ez, eye) == (r, c)


def test_points_csv_errors(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("point,x,y\nA,1,2\n")
    with pytest.raises(pts.PointsError, match="missing column"):
        pts.load_points(f)
    f.write_text("point,x,y,z,measured_cd_m2,surface\nA,1,2,zz,5,wall\n")
    with pytest.raises(pts.PointsError, match="line 2"):
        pts.load_points(f)


def test_stage_summary_checks_one_lighting_solution(tmp_path):
    """validation.csv lists every stage; at points flat over every stage's footprint, a
    point whose pixel/footprint ratios spread across the stages is reported; a point not
    flat in some stage is left unchecked, said so."""
    def stage(name, c_value, c_rel=0.01):
        sim = dict(validation.PAPER_SIMULATED, C=c_value)
        fps = flat(validation.PAPER_SIMULATED)
        fps["C"] = flat({"C": 128.0}, c_rel)["C"]
        p = tmp_path / f"v_{name}.json"
        validation.write_table(tmp_path / f"v_{name}.csv", p, name, validation.PAPER_MEASURED,
                               sim, validation.PAPER_SIMULATED, fps, 100, 0.5, 4)
        return str(p)

    paths = [stage(s, 128.0 + i) for i, s in enumerate("ABCDEF")]      # 4 % apart at most
    out = tmp_path / "validation.csv"
    assert validation.summarise(paths, str(out), spread=0.1) == ([], [])
    rows = out.read_text().splitlines()
    assert rows[0] == "stage,rmse,rmse_traced,A,B,C,D,E"
    assert [r[0] for r in rows[1:]] == list("ABCDEF")
    paths[2] = stage("C", 100.0)                                       # C 22 % low at stage C
    problems, notes = validation.summarise(paths, str(out), spread=0.1)
    assert len(problems) == 1 and problems[0].startswith("point C:") and "100.0" in problems[0]
    assert notes == []
    paths[2] = stage("C", 100.0, c_rel=0.3)                            # C not flat at stage C
    problems, notes = validation.summarise(paths, str(out), spread=0.1, flatness=0.1)
    assert problems == [] and len(notes) == 1 and notes[0].startswith("point C: not flat")
