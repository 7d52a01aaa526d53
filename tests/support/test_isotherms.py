"""Isotherm CSV: round trip and errors naming file, line and column."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.support.catalog import elastomer_shore_a20
from fmus.support.isotherms import load_isotherms, save_isotherms, synthetic_isotherms

HEADER = "temperature_c,frequency_hz,storage_modulus_pa,loss_factor\n"


def test_round_trip_and_celsius_conversion(tmp_path):
    data = synthetic_isotherms(elastomer_shore_a20(), [273.15, 298.15], [1.0, 10.0])
    back = load_isotherms(save_isotherms(data, tmp_path / "iso.csv"))
    assert_allclose(back.temperature, [273.15, 273.15, 298.15, 298.15], rtol=1e-12)
    assert_allclose(back.storage_modulus, data.storage_modulus, rtol=1e-9)
    assert_allclose(back.loss_modulus, data.loss_factor * data.storage_modulus, rtol=1e-9)
    assert (tmp_path / "iso.csv").read_text().startswith(HEADER)


@pytest.mark.parametrize(
    "body, match",
    [
        (
            "temperature_c,frequency_hz,loss_factor\n0,1,0.3\n",
            r"header: missing column\(s\) storage_modulus_pa",
        ),
        (HEADER + "0,1,1e6,0.3\n0,2,nan,0.3\n", r"line 3, column storage_modulus_pa: must be finite"),
        (HEADER + "0,1,1e6,0.3\n0,-2,1e6,0.3\n", r"line 3, column frequency_hz: must be > 0"),
        (HEADER + "0,1,1e6,0.3\n0,2,1e6,abc\n", r"line 3, column loss_factor: expected a number, got 'abc'"),
        (HEADER + "0,1,1e6,0.3\n0,2,1e6,\n", r"line 3, column loss_factor"),
        (HEADER + "0,1,1e6,0.3\n", r"at least two data rows"),
    ],
)
def test_bad_isotherm_csv(tmp_path, body, match):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(DefinitionError, match=match) as info:
        load_isotherms(p)
    assert "bad.csv" in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(DefinitionError, match="isotherm file not found"):
        load_isotherms(tmp_path / "none.csv")


def test_noise_needs_and_uses_the_given_generator():
    a = synthetic_isotherms(
        elastomer_shore_a20(), [298.15], [1.0, 10.0], noise=0.01, rng=np.random.default_rng(1)
    )
    b = synthetic_isotherms(
        elastomer_shore_a20(), [298.15], [1.0, 10.0], noise=0.01, rng=np.random.default_rng(1)
    )
    c = synthetic_isotherms(elastomer_shore_a20(), [298.15], [1.0, 10.0])
    assert_allclose(a.storage_modulus, b.storage_modulus, rtol=0)
    assert np.all(np.abs(a.storage_modulus / c.storage_modulus - 1) < 0.05)
    assert np.any(a.storage_modulus != c.storage_modulus)
