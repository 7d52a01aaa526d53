"""The FMU slave class run in Python (no FMU build): outputs equal element.py, parameters, errors, logs."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pythonfmu import Fmi2Causality
from pythonfmu.enums import Fmi2Status

from fmus.errors import DefinitionError
from fmus.support.catalog import butyl_shore_a40
from fmus.support.element import ViscoelasticElement, ViscoelasticSupport
from fmus.support.material import Material
from fmus.support.prony import PronySeries
from fmus.support.ring import RingGeometry
from fmus.support.slave import MAX_TERMS, ViscoelasticSupportSlave
from fmus.support.temperature import WLFShift

IN_U = ("x", "y", "tilt_x", "tilt_y")
IN_V = ("vx", "vy", "tilt_rate_x", "tilt_rate_y")
OUT = ("Fx", "Fy", "Mx", "My")


class Harness:
    """Drive the slave through its FMI-level get/set calls by variable name."""

    def __init__(self, tmp_path, **params):
        self.s = ViscoelasticSupportSlave(instance_name="damper", resources=str(tmp_path), visible=False)
        self.vr = {v.name: v.value_reference for v in self.s.vars.values()}
        self.s.setup_experiment(0.0, None, None)
        self.s.enter_initialization_mode()
        for name, value in params.items():
            self.set(name, value)

    def set(self, name, value):
        if isinstance(value, bool):
            self.s.set_boolean([self.vr[name]], [value])
        elif isinstance(value, int):
            self.s.set_integer([self.vr[name]], [value])
        else:
            self.s.set_real([self.vr[name]], [float(value)])

    def set_inputs(self, u, v):
        self.s.set_real([self.vr[n] for n in IN_U + IN_V], list(np.concatenate([u, v])))

    def outputs(self):
        return np.array(self.s.get_real([self.vr[n] for n in OUT]))


def _test_material_params():
    p = {
        "equilibrium_modulus": 1.0e6,
        "wlf_c1": 8.61,
        "wlf_c2": 200.4,
        "reference_temperature": 298.15,
        "glass_transition_temperature": 205.0,
        "temperature_min": 273.15,
        "temperature_max": 333.15,
    }
    for i, (e, t) in enumerate(zip([2e6, 1.5e6, 1e6, 5e5], [1e-4, 1e-3, 1e-2, 1e-1], strict=True), start=1):
        p[f"modulus_{i}"], p[f"relaxation_time_{i}"] = e, t
    for i in range(5, MAX_TERMS + 1):
        p[f"modulus_{i}"] = 0.0
    return p


def _reference_support(height=0.010):
    mat = Material(
        "ref",
        PronySeries.from_values(1e6, [2e6, 1.5e6, 1e6, 5e5], [1e-4, 1e-3, 1e-2, 1e-1]),
        WLFShift(8.61, 200.4, 298.15),
        205.0,
        temperature_range=(273.15, 333.15),
    )
    return ViscoelasticSupport(mat, RingGeometry.from_values(0.036, 0.023, height))


@pytest.mark.parametrize("temperature", [298.15, 313.15])
def test_slave_outputs_equal_the_element_over_a_harmonic_run(tmp_path, temperature):
    """Gauss-Seidel call order (inputs of t + h set before do_step(t, h)): outputs equal element.py."""
    h_fmu = Harness(tmp_path, height=0.005, temperature=temperature, **_test_material_params())
    h, w, n = 2e-4, 2 * np.pi * 80.0, 300
    amp = np.array([1e-4, -5e-5, 1e-3, 2e-4])
    t = np.arange(n + 1) * h
    u, v = amp * np.sin(w * t[:, None] + 0.3), amp * w * np.cos(w * t[:, None] + 0.3)
    h_fmu.set_inputs(u[0], v[0])
    h_fmu.s.exit_initialization_mode()
    ref = ViscoelasticElement(_reference_support(0.005), temperature=temperature)
    ref.relax(u[0])
    got, want = [h_fmu.outputs()], [ref.forces(u[0])]
    for k in range(n):
        h_fmu.set_inputs(u[k + 1], v[k + 1])
        assert h_fmu.s.do_step(t[k], h)
        got.append(h_fmu.outputs())
        ref.advance(u[k], v[k], u[k + 1], v[k + 1], h)
        want.append(ref.forces(u[k + 1]))
    assert_allclose(np.array(got), np.array(want), rtol=1e-12, atol=1e-15)
    assert np.abs(np.array(got)).max() > 1.0  # the run exercised real forces


def test_jacobi_call_order_is_the_same_run_one_step_late(tmp_path):
    """Inputs of t set before do_step(t, h): the outputs after the step are the element's forces at t."""
    fmu = Harness(tmp_path, **_test_material_params())
    h, w, n = 2e-4, 2 * np.pi * 80.0, 100
    t = np.arange(n + 1) * h
    u = np.array([1e-4, 0, 2e-3, 0]) * np.sin(w * t[:, None])
    v = np.array([1e-4, 0, 2e-3, 0]) * w * np.cos(w * t[:, None])
    fmu.set_inputs(u[0], v[0])
    fmu.s.exit_initialization_mode()
    ref = ViscoelasticElement(_reference_support(), temperature=298.15)
    ref.relax(u[0])
    fmu.s.do_step(t[0], h)  # first step sees u[0] as its end value: input held
    ref.advance(u[0], v[0], u[0], v[0], h)
    for k in range(1, n):
        fmu.set_inputs(u[k], v[k])
        fmu.s.do_step(t[k], h)
        ref.advance(u[k - 1], v[k - 1], u[k], v[k], h)
        assert_allclose(fmu.outputs(), ref.forces(u[k]), rtol=1e-12, atol=1e-15)


def test_temperature_change_takes_effect_from_the_step_it_is_present_in(tmp_path):
    fmu = Harness(tmp_path, **_test_material_params())
    u, v = np.array([1e-4, 0, 0, 0]), np.zeros(4)
    fmu.set_inputs(u, v)
    fmu.s.exit_initialization_mode()
    ref = ViscoelasticElement(_reference_support(), temperature=298.15)
    ref.relax(u)
    fmu.set("temperature", 320.0)
    fmu.s.do_step(0.0, 1e-3)
    ref.set_temperature(320.0)
    ref.advance(u, v, u, v, 1e-3)
    assert_allclose(fmu.outputs(), ref.forces(u), rtol=1e-12)
    cold = ViscoelasticElement(_reference_support(), temperature=298.15)
    cold.relax(u)
    cold.advance(u, v, u, v, 1e-3)
    assert not np.allclose(fmu.outputs(), cold.forces(u), rtol=1e-3)  # the change did matter


def test_start_values_are_the_example_a40_butyl_in_the_seed_ring(tmp_path):
    s = Harness(tmp_path).s
    mat = butyl_shore_a40()
    assert (s.outer_diameter, s.inner_diameter, s.height) == (0.036, 0.023, 0.010)
    assert s.equilibrium_modulus == mat.prony.equilibrium_modulus
    assert [getattr(s, f"relaxation_time_{i + 1}") for i in range(mat.prony.n_terms)] == list(
        mat.prony.relaxation_times
    )


def test_model_description_declares_units_and_dependencies(tmp_path):
    s = Harness(tmp_path).s
    s.to_xml()  # builds the modelDescription (start values read back)
    names = {v.name: v for v in s.vars.values()}
    assert set(ViscoelasticSupportSlave.UNITS) == set(names) - {"kinetic_factor", "shift_law"}  # every Real
    for out, deps in ViscoelasticSupportSlave.DEPENDENCIES.items():
        assert names[out].causality == Fmi2Causality.output
        assert all(names[d].causality == Fmi2Causality.input for d in deps)
    assert all(v.description for v in names.values())


@pytest.mark.parametrize(
    "name, value, match",
    [
        ("height", 0.0, r"FMU instance damper: ring\.height: ring height must be > 0"),
        ("inner_diameter", 0.040, r"ring\.inner_diameter"),
        ("modulus_2", -1.0, r"modulus_2: Prony modulus must be finite and >= 0"),
        ("relaxation_time_3", 0.0, r"relaxation_time_3: relaxation time must be finite and > 0"),
        ("equilibrium_modulus", float("nan"), r"equilibrium_modulus: must be finite"),
        ("shift_law", 7, r"shift_law: expected 0 \(WLF\) or 1 \(Arrhenius\)"),
        ("reference_temperature", -5.0, r"reference_temperature: absolute temperature must be > 0 K"),
    ],
)
def test_bad_parameters_fail_at_initialization_naming_the_variable(tmp_path, name, value, match):
    fmu = Harness(tmp_path)
    fmu.set(name, value)
    with pytest.raises(DefinitionError, match=match):
        fmu.s.exit_initialization_mode()


def test_out_of_range_temperature_is_logged_as_a_warning(tmp_path):
    fmu = Harness(tmp_path)
    fmu.s.exit_initialization_mode()
    fmu.set("temperature", 273.15 + 75.0)
    fmu.s.do_step(0.0, 1e-3)
    msgs = [m for m in fmu.s.log_queue if m.status == Fmi2Status.warning]
    assert len(msgs) == 1 and "15.0 K above the fitted master-curve range" in msgs[0].msg


def test_non_finite_input_fails_the_step_with_an_error_log(tmp_path):
    fmu = Harness(tmp_path)
    fmu.s.exit_initialization_mode()
    fmu.set("vy", float("nan"))
    assert fmu.s.do_step(0.0, 1e-3) is False
    assert any(m.status == Fmi2Status.error and "non-finite input" in m.msg for m in fmu.s.log_queue)
