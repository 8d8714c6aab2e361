"""The plan's thresholds at their boundaries: each rule of radpano/policy.py on both sides
of the value where its decision turns (a `<=` turned into `<` moves the decision at the
boundary only, so a test far from it cannot see the change)."""
from __future__ import annotations

import math
from typing import Any

import pytest

from radpano import policy
from radpano.enclosure import Analysis

PM = dict(policy.PHOTON_MAP_DEFAULTS)


def analysis(*, rho: float = 0.8, rho_total: float | None = None,
             sources: list[dict[str, Any]] | None = None, mean_free_path: float = 2.0,
             windows: list[dict[str, Any]] | None = None, sky: bool = False,
             view: dict[str, Any] | None = None) -> Analysis:
    return Analysis(counts={}, materials={}, area=50.0, rho=rho,
                    rho_total=rho if rho_total is None else rho_total, volume=25.0,
                    mean_free_path=mean_free_path, sources=sources or [lamp()],
                    virtual_surfaces=[], rough_specular=[], pure_specular=[],
                    specular_surfaces=0, sky=sky, notes=[], windows=windows or [],
                    view=view)


def lamp(**kw: Any) -> dict[str, Any]:
    s = {"kind": "light", "distant": False, "surface": "lamp", "distance_m": 2.0,
         "extent_m": 0.1, "angular_size_rad": 0.05, "glow_radius": 0.0,
         "solid_angle_sr": 0.002}
    s.update(kw)
    return s


def sky(deg: float) -> dict[str, Any]:
    return lamp(kind="sky (glow)", distant=True, surface="sky",
                angular_size_rad=math.radians(deg))


class Puts(dict):
    def __call__(self, k: str, value: Any, reason: str, source: str) -> None:
        self[k] = {"value": value, "reason": reason, "source": source}


# ---------------------------------------------------------------- the -ab rule

def test_bounces_at_the_target_exactly():
    """rho^(n+1) <= eps: at eps = rho^5 exactly n is 4; a hair below it, 5."""
    assert policy.bounces(0.5, 0.5 ** 5, 100)[0] == 4
    assert policy.bounces(0.5, 0.5 ** 5 * (1 - 1e-9), 100)[0] == 5
    assert policy.bounces(0.5, 0.5 ** 5 * (1 + 1e-9), 100)[0] == 4


def test_bounces_capped_only_above_the_cap():
    n = policy.bounces(0.8, 0.01, 100)[0]           # 0.8^21 < 0.01 <= 0.8^20
    assert n == 20
    assert policy.bounces(0.8, 0.01, n) == (n, 0.8 ** (n + 1), False)
    assert policy.bounces(0.8, 0.01, n - 1) == (n - 1, 0.8 ** n, True)


def test_reflectance_bounds():
    assert policy.bounces(0.0, 0.05, 8) == (0, 0.0, False)
    assert policy.bounces(1.0, 0.05, 8) == (8, 1.0, True)
    assert policy.bounces(1 - 1e-9, 0.05, 8)[2] is True
    assert policy.bounces(1e-9, 0.05, 8) == (0, 1e-9, False)


# ---------------------------------------------------------------- the photon map's rules

def test_photon_map_only_above_min_bounces():
    a, m = analysis(), int(PM["min_bounces"])
    assert policy.choose_lighting(a, m, {}, PM)[0] == "ambient"
    assert policy.choose_lighting(a, m + 1, {}, PM)[0] == "photon_map"
    assert policy.choose_lighting(a, m + 1, {}, {**PM, "min_bounces": m + 1})[0] == "ambient"


def test_photon_map_up_to_max_specular():
    lim = float(PM["max_specular"])
    assert lim == 0.2                 # 0.125 / 0.625 is 0.2 exactly in binary floats too
    at = analysis(rho=0.5, rho_total=0.625)
    assert (at.rho_total - at.rho) / at.rho_total == lim
    over = analysis(rho=0.5 - 1e-6, rho_total=0.625)
    assert policy.choose_lighting(at, 10, {}, PM)[0] == "photon_map"
    method, why = policy.choose_lighting(over, 10, {}, PM)
    assert method == "ambient" and "max_specular" in why


def test_photon_count_clamped_at_both_ends():
    per = float(PM["photons_per_m2"])
    lo, hi = int(PM["min_photons"]), int(PM["max_photons"])
    assert policy.photon_count(lo / per, PM) == lo
    assert policy.photon_count(lo / per * 0.5, PM) == lo
    assert policy.photon_count(lo / per * 2, PM) == 2 * lo
    assert policy.photon_count(hi / per, PM) == hi
    assert policy.photon_count(hi / per * 2, PM) == hi


# ---------------------------------------------------------------- -ds: big sources

@pytest.mark.parametrize("extent,subdivided", [(0.2 * 2.0, False), (0.2 * 2.0 * 1.001, True)])
def test_ds_subdivides_only_sources_wider_than_its_threshold(extent, subdivided):
    """A source is subdivided when it subtends more than -ds (0.2) from a receiver at the
    nearer of its distance and the mean free path: at exactly 0.2 rad, one shadow ray."""
    put = Puts()
    a = analysis(sources=[lamp(extent_m=extent, distance_m=5.0)], mean_free_path=2.0)
    policy._shadows(a, put, {"ds": 0.2, "dj": 0.7}, {})
    assert (put["ds"]["value"] == 0.2) is subdivided
    assert (put["ds"]["value"] == 0) is not subdivided


# ---------------------------------------------------------------- -lw: the deepest level

@pytest.mark.parametrize("ab", [1, 4, 8])
def test_lw_kept_at_exactly_what_the_deepest_level_needs(ab):
    need = policy.lw_for(ab)
    assert need <= policy.AVGREFL ** ab / 10 < need * 1.01      # three digits, rounded down
    put, opts = Puts(), {}
    policy._limits(analysis(), put, opts, {"lw": need}, {}, ab)
    assert put["lw"]["value"] == need and put["lw"]["source"] == "default"
    put = Puts()
    policy._limits(analysis(), put, opts, {"lw": need * 1.0001}, {}, ab)
    assert put["lw"]["value"] == pytest.approx(need) and put["lw"]["source"] == "scene"


def test_lw_rounding_hand_values():
    assert policy.lw_for(1) == 0.05                 # 0.5 / 10
    assert policy.lw_for(3) == 0.0125               # 0.125 / 10
    assert policy.lw_for(8) == pytest.approx(3.9e-4)   # 0.000390625 down to three digits


# ---------------------------------------------------------------- daylight: sky and sun

def _day(sources: list[dict[str, Any]], **kw: Any) -> dict[str, Any]:
    extras: dict[str, Any] = {}
    policy._daylight(analysis(sources=sources, **kw), Puts(), {"ad": 512}, extras, {})
    return extras.get("daylight", {})


def test_a_sky_is_a_glow_over_90_degrees_or_more():
    assert _day([sky(90.0)])["skies"] == ["sky"]
    assert _day([sky(89.99)]) == {}


def test_a_sun_is_a_distant_light_up_to_two_degrees():
    sun = lambda deg: lamp(distant=True, surface="sun", angular_size_rad=math.radians(deg))
    assert _day([sun(policy.SUN_MAX_DEG)])["suns"] == ["sun"]
    assert _day([sun(policy.SUN_MAX_DEG * 1.0001)]) == {}


def test_open_view_threshold():
    """A viewpoint whose rays meet a surface less often than OPEN_VIEW is outdoors: no
    -ad for windows; at exactly OPEN_VIEW it is an interior lit through them."""
    win = [{"area_m2": 2.0, "surface": "w"}]
    out = _day([sky(180.0)], windows=win, view={"hit_fraction": policy.OPEN_VIEW - 1e-6})
    assert any("sees the sky directly" in r for r in out["reasons"])
    inside = _day([sky(180.0)], windows=win, view={"hit_fraction": policy.OPEN_VIEW})
    assert any("through 1 window" in r for r in inside["reasons"])


def test_window_samples_raise_ad_only_above_base():
    """-ad is raised only when WINDOW_SAMPLES * pi / omega exceeds the base -ad."""
    mfp = 2.0
    for b, raised in ((512, False), (511, True)):
        area = policy.WINDOW_SAMPLES * math.pi * mfp ** 2 / 512     # need = 512 exactly
        put, extras = Puts(), {}
        a = analysis(sources=[sky(180.0)], windows=[{"area_m2": area, "surface": "w"}],
                     mean_free_path=mfp)
        policy._daylight(a, put, {"ad": b}, extras, {})
        assert put["ad"]["value"] == (512 if raised else b)
        assert (put["ad"]["source"] == "scene") is raised


# ---------------------------------------------------------------- a .rif's QUALITY

def test_quality_sets_the_target_the_readme_states():
    """LOW, MEDIUM, HIGH: interreflected light left out at most 10 %, 3 %, 1 % (README)."""
    assert policy.QUALITY_TARGET == {"LOW": 0.1, "MEDIUM": 0.03, "HIGH": 0.01}


@pytest.mark.parametrize("word,target,ab", [("Low", 0.1, 6), ("medium", 0.03, 9),
                                            ("HI", 0.01, 12)])
def test_a_rifs_quality_reaches_the_plan(tmp_path, rad_env, word, target, ab):
    """From the .rif's word (rad reads its first letter) to the plan's target and -ab: in a
    room of rho 0.7, the least n with 0.7^(n+1) <= target (hand values: 0.7^7 = 0.082,
    0.7^10 = 0.028, 0.7^13 = 0.0097, each the first below its target)."""
    from radpano import plan as pl, rif
    (tmp_path / "room.rad").write_text(
        "void plastic walls\n0\n0\n5 .7 .7 .7 0 0\n!genbox walls room 4 3 3 -i\n"
        "void light bulb\n0\n0\n3 100 100 100\nbulb sphere lamp\n0\n0\n4 2 1.5 2.8 0.02\n")
    (tmp_path / "m.rif").write_text(f"scene= room.rad\nQUALITY= {word}\n"
                                    "view= v -vp 2 1.5 1.2 -vd 1 0 0\n")
    r = rif.load_rif(tmp_path / "m.rif")
    p = pl.build_plan(pl.PlanScene(r.files, tmp_path, r.viewpoint, model={"quality": r.quality}),
                      pl.PlanConfig(base={"lw": 1e-5}, max_bounces=100,
                                    photon_map={"use": "off"}), rad_env)
    assert p["target_accuracy"] == target
    assert p["options"]["ab"]["value"] == ab
    assert 0.7 ** (ab + 1) <= target < 0.7 ** ab
