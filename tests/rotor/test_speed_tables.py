"""Speed-table interpolation of speed-dependent bearings (``interpolation``, ``extrapolation``) and the
statement of how each table is read, and of the overdamped pairs, in ``modes``/``campbell`` output.

Closed forms: a coefficient table sampled from a cubic polynomial of the speed (the not-a-knot spline of
>= 4 points is that cubic, inside and outside the table); linear interpolation = the chord between the
bracketing points, linear extrapolation = the end chord's line; clamp = the end value. On the rotor: a
mass on a massless shaft element over each bearing (massless rotations: every node on its own bearing), so
the modes are ``sqrt(k(Omega) / m)`` and ``-zeta w +/- i w sqrt(1 - zeta^2)``.
"""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.rotor import campbell, load_rotor, modes
from fmus.rotor.elements import RPM, bearing

SPEEDS = np.array([0.0, 2000.0, 4000.0, 7000.0, 10000.0]) * RPM


def _k(w):
    """A cubic stiffness law [N/m] of the speed [rad/s]."""
    x = w / 1000.0
    return 1e6 + 2e4 * x + 3e3 * x**2 - 1.5e2 * x**3


@pytest.mark.parametrize("extrapolation", ["clamp", "extrapolate", "error"])
@pytest.mark.parametrize("interpolation", ["linear", "cubic"])
def test_table_reading_matches_the_closed_forms(interpolation, extrapolation):
    b = bearing(0, kxx=_k(SPEEDS), kyy=2 * _k(SPEEDS), cxx=0.5 * _k(SPEEDS) / 1e4, speeds=SPEEDS,
                interpolation=interpolation, extrapolation=extrapolation, source=("r.toml", "bearings[0]"))
    inside = np.array([300.0, 2500.0, 5555.0, 9999.0]) * RPM
    outside = np.array([-500.0, 12000.0]) * RPM
    for w in inside:
        k, c = b.coefficients(w)
        if interpolation == "cubic":
            expect = _k(w)
        else:
            j = np.searchsorted(SPEEDS, w) - 1
            t = (w - SPEEDS[j]) / (SPEEDS[j + 1] - SPEEDS[j])
            expect = (1 - t) * _k(SPEEDS[j]) + t * _k(SPEEDS[j + 1])
        assert_allclose([k[0, 0], k[1, 1], c[0, 0]], [expect, 2 * expect, 0.5 * expect / 1e4], rtol=1e-12)
    for w in outside:
        if extrapolation == "error":
            with pytest.raises(DefinitionError) as exc:
                b.coefficients(w)
            assert exc.value.field == "bearings[0]" and "outside the speed table 0..10000 rpm" in str(exc.value)
            continue
        k = b.coefficients(w)[0][0, 0]
        if extrapolation == "clamp":
            expect = _k(SPEEDS[0] if w < 0 else SPEEDS[-1])
        elif interpolation == "cubic":
            expect = _k(w)
        else:
            j = 0 if w < 0 else -2
            slope = (_k(SPEEDS[j + 1]) - _k(SPEEDS[j])) / (SPEEDS[j + 1] - SPEEDS[j])
            expect = _k(SPEEDS[j]) + slope * (w - SPEEDS[j])
        assert k == pytest.approx(expect, rel=1e-12)


ROTOR = """kind = "fe"
[[materials]]
name = "s"
youngs_modulus = 211e9
density = 0.0
poisson = 0.3
[[shaft]]
length = 0.3
outer_diameter = 0.05
material = "s"
[[point_masses]]
node = 0
mass = 10.0
[[point_masses]]
node = 1
mass = 10.0
[[bearings]]
node = 0
name = "journal"
speeds_rpm = [0, 2000, 4000, 7000, 10000]
kxx = {k}
kyy = {k}
{extra}
[[bearings]]
node = 1
name = "squeeze"
kxx = 4e6
kyy = 4e6
cxx = {c_od}
cyy = {c_od}
"""
M_NODE = 10.0
C_OVERDAMPED = 0.9995 * 2 * np.sqrt(4e6 * M_NODE)  # zeta = 0.9995 > 0.999: not a mode


def _file(tmp_path, extra="", name="r.toml"):
    p = tmp_path / name
    p.write_text(ROTOR.format(k=_k(SPEEDS).tolist(), extra=extra, c_od=C_OVERDAMPED))
    return p


@pytest.mark.parametrize(
    "extra, rpm, k_expect",
    [
        ("", 12000.0, _k(SPEEDS[-1])),  # default: linear, clamped (the behaviour before the option existed)
        ('interpolation = "cubic"', 5555.0, _k(5555.0 * RPM)),
        ('interpolation = "cubic"\nextrapolation = "extrapolate"', 11000.0, _k(11000.0 * RPM)),
    ],
)
def test_modes_of_the_file_follow_its_table_reading_and_say_so(tmp_path, capsys, extra, rpm, k_expect):
    from orchestrator.cli import main

    p = _file(tmp_path, extra)
    assert main(["modes", str(p), "--speed-rpm", str(rpm), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    [tab] = out["speed_tables"]
    assert tab["element"] == "bearings[0]" and tab["name"] == "journal"
    assert tab["interpolation"] == ("cubic" if "cubic" in extra else "linear")
    assert tab["extrapolation"] == ("extrapolate" if "extrapolate" in extra else "clamp")
    assert tab["speed_range_rpm"] == [0.0, 10000.0]
    f = [m["frequency_hz"] for m in out["modes"]]
    assert_allclose(f, np.full(2, np.sqrt(k_expect / M_NODE) / (2 * np.pi)), rtol=1e-8)
    # the overdamped bearing's pairs are listed apart, not as modes
    zeta = 0.9995
    over = out["overdamped_pairs"]
    assert len(over) == 2
    w = np.sqrt(4e6 / M_NODE)
    for o in over:
        assert o["eigenvalue_real"] == pytest.approx(-zeta * w, rel=1e-9)
        assert o["eigenvalue_imag"] == pytest.approx(w * np.sqrt(1 - zeta**2), rel=1e-6)
    assert "0.999" in out["overdamped_rule"]
    main(["modes", str(p), "--speed-rpm", str(rpm)])
    text = capsys.readouterr().out
    assert "speed table bearings[0] 'journal'" in text and "2 overdamped pair(s) not listed" in text


def test_campbell_excludes_the_same_overdamped_pairs_and_states_the_tables(tmp_path, capsys):
    from orchestrator.cli import main

    p = _file(tmp_path, 'interpolation = "cubic"')
    res = campbell(p, np.array([0.0, 3000.0, 6000.0]) * RPM, n_modes=4)
    ref = modes(p, 3000.0 * RPM)
    assert ref.overdamped.size == 2 and ref.frequency_hz.size == 2  # only the journal bearing's two modes
    tracked = res.frequency_hz[1][np.isfinite(res.frequency_hz[1])]
    assert_allclose(np.sort(tracked), ref.frequency_hz, rtol=1e-9)  # no track on an overdamped pair
    assert main(["campbell", str(p), "--speeds-rpm", "0:6000:3", "--n-modes", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["speed_tables"][0]["interpolation"] == "cubic" and "never tracked" in out["overdamped_rule"]


def test_error_extrapolation_outside_the_table_is_a_one_line_cli_error(tmp_path, capsys):
    from orchestrator.cli import main

    p = _file(tmp_path, 'extrapolation = "error"')
    assert main(["modes", str(p), "--speed-rpm", "5000"]) == 0
    capsys.readouterr()
    assert main(["modes", str(p), "--speed-rpm", "12000"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{p}: bearings[0]: speed 12000 rpm is outside" in err


@pytest.mark.parametrize(
    "extra, field, message",
    [
        ('interpolation = "spline"', "bearings[0].interpolation", "must be one of linear, cubic"),
        ('extrapolation = "wrap"', "bearings[0].extrapolation", "must be one of clamp, extrapolate, error"),
    ],
)
def test_bad_table_options_are_refused(tmp_path, extra, field, message):
    with pytest.raises(DefinitionError) as exc:
        load_rotor(_file(tmp_path, extra))
    assert exc.value.field == field and message in exc.value.message


def test_table_options_without_a_table_and_non_increasing_speeds_are_refused(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(ROTOR.format(k=1e6, extra='interpolation = "cubic"', c_od=1.0).replace(
        "speeds_rpm = [0, 2000, 4000, 7000, 10000]\n", ""))
    with pytest.raises(DefinitionError, match="bearings.0..interpolation: applies to a speed table only"):
        load_rotor(p)
    p.write_text(ROTOR.format(k=_k(SPEEDS).tolist(), extra="", c_od=1.0).replace("4000, 7000", "7000, 4000"))
    with pytest.raises(DefinitionError, match="bearings.0..speeds_rpm: must be strictly increasing"):
        load_rotor(p)
