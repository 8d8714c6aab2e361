"""radpano/cct.py (and bin/cct.py): Planckian colour in Radiance RGB at unit luminance."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, strategies as st

from conftest import ROOT

from radpano import cct

W = np.array([0.265105820, 0.670105820, 0.064788360])


@given(st.floats(min_value=cct.KMIN, max_value=cct.KMAX))
def test_unit_luminance(kelvin):
    assert np.dot(W, cct.cct_to_rgb(kelvin)) == pytest.approx(1.0, abs=1e-12)


def test_illuminant_a_on_the_locus():
    # CIE 15:2004, Table T.3: illuminant A is a Planckian radiator at 2856 K,
    # x = 0.44757, y = 0.40745 (CIE 1931 2-degree observer).
    x, y = cct.planckian_xy(2856)
    assert x == pytest.approx(0.44757, abs=1e-3)
    assert y == pytest.approx(0.40745, abs=1e-3)


def test_6504_k_near_d65():
    # D65 (0.3127, 0.3290) lies just above the locus (Duv ~ +0.003): ~0.0055 in xy.
    x, y = cct.planckian_xy(6504)
    assert np.hypot(x - 0.3127, y - 0.3290) < 0.006


def test_equal_energy_white_is_radiance_white():
    assert cct.xy_to_rgb(1 / 3, 1 / 3) == pytest.approx((1, 1, 1), abs=1e-12)


def test_warmer_is_redder():
    ks = np.linspace(2000, 20000, 50)
    rb = [r / b for r, g, b in map(cct.cct_to_rgb, ks)]
    assert all(a > b for a, b in zip(rb, rb[1:]))
    r, g, b = cct.cct_to_rgb(3961)
    assert r > g > b


def test_primaries_matrix():
    m = cct.M_RGB2XYZ
    assert m[1] == pytest.approx(W, abs=1e-8), "Y row = Radiance's luminance weights"
    for c, rgb in zip("rgb", np.eye(3)):
        assert cct.rgb_to_xy(rgb) == pytest.approx(cct.PRIMARIES[c], abs=1e-12)
    assert cct.rgb_to_xy((1, 1, 1)) == pytest.approx((1 / 3, 1 / 3), abs=1e-12)


@pytest.mark.parametrize("kelvin", [1667, 2856, 3961, 4000, 6504, 25000])
def test_round_trip(kelvin):
    assert cct.rgb_to_xy(cct.cct_to_rgb(kelvin)) == pytest.approx(
        cct.planckian_xy(kelvin), abs=1e-12)


def test_locus_continuous_at_branches():
    for t in (2222, 4000):
        a, b = cct.planckian_xy(t - 1e-6), cct.planckian_xy(t + 1e-6)
        assert a == pytest.approx(b, abs=2e-4)


def test_out_of_range():
    with pytest.raises(ValueError, match="1667"):
        cct.cct_to_rgb(1000)


def test_cli():
    p = subprocess.run([sys.executable, str(ROOT / "bin" / "cct.py"), "3961"],
                       capture_output=True, text=True, check=True)
    rgb = [float(v) for v in p.stdout.split()]
    assert rgb == pytest.approx(cct.cct_to_rgb(3961), abs=1e-6)
    p = subprocess.run([sys.executable, str(ROOT / "bin" / "cct.py"), "100"],
                       capture_output=True, text=True)
    assert p.returncode == 1 and p.stderr.startswith("cct: ") and p.stdout == ""
