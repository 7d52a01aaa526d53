"""Material TOML format: loading, validation errors naming file and field, range warnings."""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.support.material import MasterCurveRangeWarning, load_material, save_material

MATERIALS = Path(__file__).resolve().parents[2] / "examples" / "pmb_viscoelastic" / "materials"

GOOD = """
name = "test"
reference_temperature = 298.15
glass_transition_temperature = 205.0
kinetic_factor = true
temperature_range = [273.15, 333.15]
[prony]
equilibrium_modulus = 1.0e6
moduli = [2.0e6, 1.0e6]
relaxation_times = [1.0e-3, 1.0e-1]
[shift]
law = "wlf"
c1 = 8.61
c2 = 200.4
"""


def _write(tmp_path, text):
    p = tmp_path / "mat.toml"
    p.write_text(text)
    return p


def test_load_and_save_round_trip(tmp_path):
    mat = load_material(_write(tmp_path, GOOD))
    assert mat.name == "test" and mat.prony.n_terms == 2 and mat.shift.law == "wlf"
    again = load_material(save_material(mat, tmp_path / "copy.toml", extra={"fit": {"points": 3}}))
    w = np.logspace(0, 4, 9)
    for t in (280.0, 298.15, 330.0):
        assert_allclose(again.complex_modulus(w, t), mat.complex_modulus(w, t), rtol=1e-15)


@pytest.mark.parametrize("name", ["butyl_shore_a40", "elastomer_shore_a20"])
def test_example_materials_load(name):
    mat = load_material(MATERIALS / f"{name}.toml")
    assert mat.name == name
    assert "ASSUMED" in mat.source


@pytest.mark.parametrize(
    "old, new, match",
    [
        ("moduli = [2.0e6, 1.0e6]", "moduli = [2.0e6, -1.0e6]", r"mat\.toml: prony\.moduli\[1\]: .*>= 0 Pa"),
        (
            "relaxation_times = [1.0e-3, 1.0e-1]",
            "relaxation_times = [1.0e-3, -1.0e-1]",
            r"prony\.relaxation_times\[1\]: relaxation time must be > 0",
        ),
        ("moduli = [2.0e6, 1.0e6]", "moduli = [2.0e6, nan]", r"prony\.moduli\[1\]: must be finite"),
        ("equilibrium_modulus = 1.0e6", "equilibrium_modulus = nan", r"prony\.equilibrium_modulus"),
        ("c1 = 8.61", "c1 = nan", r"shift\.c1: expected a finite number"),
        ('law = "wlf"', 'law = "vft"', r"shift\.law: unknown shift law 'vft'"),
        ("c2 = 200.4", "c2 = 20.0", r"shift\.c2: WLF law undefined at T_min"),
        (
            "reference_temperature = 298.15",
            "reference_temperature = 25.0\n# degC by mistake",
            r"reference_temperature: 25 K is outside .* in kelvin, not degC",
        ),
        (
            "glass_transition_temperature = 205.0",
            "glass_transition_temperature = -70.0",
            r"glass_transition_temperature: absolute temperature must be > 0 K",
        ),
        (
            "temperature_range = [273.15, 333.15]",
            "temperature_range = [333.15, 273.15]",
            r"temperature_range",
        ),
        ("kinetic_factor = true", 'kinetic_factor = "yes"', r"kinetic_factor: expected true or false"),
        ("c2 = 200.4", "", r"shift\.c2: missing"),
    ],
)
def test_bad_material_file_names_file_and_field(tmp_path, old, new, match):
    assert old in GOOD
    with pytest.raises(DefinitionError, match=match):
        load_material(_write(tmp_path, GOOD.replace(old, new)))


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(DefinitionError, match="material file not found"):
        load_material(tmp_path / "nope.toml")
    with pytest.raises(DefinitionError, match="not valid TOML"):
        load_material(_write(tmp_path, "name = [unclosed"))


def test_temperature_outside_fitted_range_warns_by_how_much(tmp_path):
    mat = load_material(_write(tmp_path, GOOD))
    with pytest.warns(
        MasterCurveRangeWarning, match=r"72\.0 degC is 12\.0 K above the fitted master-curve range"
    ):
        mat.complex_modulus(10.0, 273.15 + 72.0)
    with pytest.warns(MasterCurveRangeWarning, match=r"5\.0 K below"):
        mat.complex_modulus(10.0, 268.15)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # inside the range: no warning
        mat.complex_modulus(10.0, 300.0)
