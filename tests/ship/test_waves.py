"""Sea states: JONSWAP normalisation, wave synthesis and bad input."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from fmus.errors import DefinitionError
from fmus.ship.waves import JonswapSea, RegularWave, jonswap


def _m0(hs, tp, gamma):
    """Zeroth spectral moment by adaptive quadrature, split at the peak region for accuracy."""
    wp = 2 * math.pi / tp

    def s(w):
        return float(jonswap(np.array([w]), hs, tp, gamma=gamma)[0])

    return (quad(s, 0, 1.5 * wp, limit=400, points=[0.5 * wp, wp])[0]
            + quad(s, 1.5 * wp, np.inf, limit=400)[0])


def test_pierson_moskowitz_integrates_to_hs2_over_16_exactly():
    # gamma = 1: the normalisation is exact, m0 = Hs^2/16 to quadrature accuracy
    assert_allclose(_m0(4.0, 10.0, 1.0), 4.0**2 / 16, rtol=1e-8)


@pytest.mark.parametrize("gamma", [2.0, 3.3, 5.0])
def test_jonswap_integrates_to_hs2_over_16_within_one_percent(gamma):
    # DNV's A_gamma = 1 - 0.287 ln(gamma) is an approximation stated to hold within about 1 %
    assert_allclose(_m0(6.0, 12.0, gamma), 6.0**2 / 16, rtol=0.01)


def test_jonswap_peaks_at_the_peak_frequency():
    w = np.linspace(0.2, 1.5, 20001)
    assert_allclose(w[np.argmax(jonswap(w, 3.0, 9.0, gamma=3.3))], 2 * math.pi / 9.0, rtol=1e-3)


def test_synthesised_sea_has_the_spectral_variance():
    sea = JonswapSea(hs=5.0, tp=11.0, seed=7, n_components=400)
    comp = sea.components(omega_range=(0.1, 1.1))
    inside = sea.captured_fraction((0.1, 1.1)) * 5.0**2 / 16
    # sum a_k^2 / 2 is a Riemann sum of the spectrum over the range (bin-jittered)
    assert_allclose(np.sum(comp.amplitude**2) / 2, inside, rtol=0.02)
    # and a long record has that variance (3 h, about 1000 waves: statistical scatter of a few %)
    t = np.arange(0.0, 10800.0, 0.5)
    assert_allclose(np.var(comp.elevation(t)), inside, rtol=0.05)
    # the database stops at 1.1 rad/s: the tail above it holds 5.7 % of m0 for Tp = 11 s
    assert_allclose(sea.captured_fraction((0.1, 1.1)), 0.943, atol=0.002)


def test_seed_fixes_the_phases():
    a = JonswapSea(hs=2.0, tp=8.0, seed=1).components(omega_range=(0.1, 1.1))
    b = JonswapSea(hs=2.0, tp=8.0, seed=1).components(omega_range=(0.1, 1.1))
    c = JonswapSea(hs=2.0, tp=8.0, seed=2).components(omega_range=(0.1, 1.1))
    assert_allclose(a.phase, b.phase, rtol=0, atol=0)
    assert np.max(np.abs(a.phase - c.phase)) > 0.1


def test_regular_wave_elevation_is_a_cosine():
    comp = RegularWave(amplitude=1.5, omega=0.6).components()
    t = np.linspace(0, 30, 7)
    assert_allclose(comp.elevation(t), 1.5 * np.cos(0.6 * t), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kwargs, field", [
    ({"hs": 0.0, "tp": 10.0}, "Hs"), ({"hs": -1.0, "tp": 10.0}, "Hs"),
    ({"hs": 2.0, "tp": 0.0}, "Tp"), ({"hs": 2.0, "tp": -3.0}, "Tp"),
    ({"hs": 2.0, "tp": 10.0, "heading": float("nan")}, "heading"),
    ({"hs": 2.0, "tp": 10.0, "heading": float("inf")}, "heading"),
    ({"hs": 2.0, "tp": 10.0, "heading": "bow"}, "heading"),
])
def test_bad_sea_state_names_the_field(kwargs, field):
    with pytest.raises(DefinitionError, match=f"{field}: must be"):
        JonswapSea(**kwargs)


def test_regular_wave_outside_database_range_is_rejected():
    with pytest.raises(DefinitionError, match=r"frequency: regular wave frequency 2 rad/s is outside"):
        RegularWave(amplitude=1.0, omega=2.0).components(omega_range=(0.1, 1.1))
    with pytest.raises(DefinitionError, match="amplitude"):
        RegularWave(amplitude=0.0, omega=0.5)


def test_sea_state_from_table():
    from fmus.ship.waves import sea_state_from_table

    sea = sea_state_from_table({"kind": "jonswap", "hs": 3.0, "tp": 9.0, "heading_deg": 150.0, "seed": 4})
    assert isinstance(sea, JonswapSea) and sea.seed == 4
    assert_allclose(sea.heading, math.radians(150.0))
    reg = sea_state_from_table({"kind": "regular", "amplitude": 1.0, "omega": 0.4})
    assert isinstance(reg, RegularWave) and reg.heading == math.pi
    with pytest.raises(DefinitionError, match=r"exp.toml: sea_state.Hs: must be > 0"):
        sea_state_from_table({"kind": "jonswap", "hs": 0.0, "tp": 9.0}, file="exp.toml")
    with pytest.raises(DefinitionError, match=r"sea_state.tp: missing"):
        sea_state_from_table({"kind": "jonswap", "hs": 1.0})
    with pytest.raises(DefinitionError, match=r"sea_state.heading_deg: must be a finite number"):
        sea_state_from_table({"kind": "regular", "amplitude": 1.0, "omega": 0.4, "heading_deg": "nan"})
    with pytest.raises(DefinitionError, match=r"sea_state.kind: must be"):
        sea_state_from_table({"kind": "tsunami"})
