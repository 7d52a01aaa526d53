"""HMBTR closed loop in libcosim against our Jacobi master: the same SSP gives the same trajectory.

The HMBTR system (rotor + amplifier + controller pythonfmu FMUs, ``examples/hmbtr``) runs with the
``levitation`` parameter set (the rotor starts 0.1 mm off centre, so the trajectory is not zero without
excitation) and its system inputs held at 0: in libcosim (``libcosimpy``, in a subprocess) through
:func:`export_flat`, and in our master with ``algorithm="jacobi"`` (libcosim's fixed-step algorithm
couples the same way). libcosim reports from ``t0 + h``, so its row ``n`` is our row ``n + 1``.

Tolerance: 1e-9 of each signal's peak, over 0.05 s (250 steps of 200 us). The two runs are not bit
identical: libcosim hands the FMUs the step ``to_double(t_n + h) - to_double(t_n)``, a few ulps off ``h``
from the third step on, so the rotor's ZOH matrices and the amplifier's current-loop integration differ at
rounding level (first deviation ~1e-16 at t = 3 h). Under Jacobi the loop is unstable at 200 us (the
documented mode near 478 Hz; with this initial offset the DAC and the coil currents also hit their limits
within the first steps), and it amplifies that rounding about 5.7 times per 10 ms. Measured deviation
(largest over the six signals, of the peak, up to t): 1.1e-15 at 0.01 s, 2.0e-13 at 0.04 s, 1.1e-12 at
0.05 s, 6.1e-12 at 0.06 s, 1.9e-10 at 0.08 s, 5.7e-9 at 0.1 s (1e-9 is crossed near 0.09 s). So 0.05 s
leaves ~900x margin. A real difference is far larger: libcosim without the parameter set deviates by 1.0
of the peak, with exc_DE_x held at 1 mV by 2e-3, and a one-step shift of the trajectory is 0.53.

Nothing here is skipped: if libcosim cannot load or run the exported system, ``run_libcosim_isolated``
raises ``FmuError`` with libcosim's message and the test fails.
"""

from __future__ import annotations

import numpy as np
import pytest
from _ssp_helpers import component, connection, connector, write_ssd
from numpy.testing import assert_allclose

from orchestrator.errors import WiringError
from orchestrator.fmu import start_values
from orchestrator.libcosim import export_flat, run_libcosim_isolated
from orchestrator.master import load_system, simulate

STEP = 2e-4  # s, the HMBTR macro step (= controller sample period)
STOP = 0.05  # s, before the Jacobi-unstable mode has amplified rounding to 1e-9 (module docstring)
RECORD = [
    "y_DE_x",
    "y_NDE_x",
    "rotor.sensor_DE.x",
    "rotor.sensor_NDE.x",
    "rotor.AMB_DE.x",
    "rotor.AMB_NDE.x",
]
OFFSET = 1e-4  # m, the levitation set's initial displacement at sensors and bearings


@pytest.fixture(scope="module")
def hmbtr(built_examples):
    return built_examples / "hmbtr"


def _resolved(system, comp):
    """{variable: value} that the master (and the export) apply to ``comp``."""
    desc = system.descriptions[comp]
    return {var.name: value for var, value in start_values(desc, comp, system.structure.parameters[comp])}


def test_export_writes_the_parameter_set_and_zero_inputs_libcosim_applies(hmbtr, tmp_path):
    system = load_system(hmbtr, parameter_set="levitation")
    assert set(system.inputs) == {"F_DE_x", "F_NDE_x", "exc_DE_x", "exc_NDE_x", "speed"}
    out = export_flat(system, tmp_path / "flat", system_inputs=dict.fromkeys(system.inputs, 0.0))
    flat = load_system(out)
    assert flat.inputs == () and flat.outputs == ()
    # 8 component-to-component connections kept; 5 from system inputs and 2 to system outputs dropped.
    assert len(flat.links) == 8
    for name in ("AMB_DE.x", "AMB_NDE.x", "sensor_DE.x", "sensor_NDE.x"):
        assert _resolved(flat, "rotor")[f"initial.{name}"] == OFFSET
    assert _resolved(flat, "controller")["sensor_gain"] == 8000.0  # parameters.ssv, under the set
    assert _resolved(flat, "amplifier") == _resolved(system, "amplifier")
    assert _resolved(flat, "rotor") == {**_resolved(system, "rotor"), "AMB_DE.Fx_ext": 0.0, "AMB_NDE.Fx_ext": 0.0,
                                        "speed": 0.0}
    # the controller inputs the system inputs drove: left unconnected, start value 0
    assert _resolved(flat, "controller") == {**_resolved(system, "controller"), "ch_1.exc": 0.0, "ch_2.exc": 0.0}
    # the flat system is the same system for our master, bit for bit
    record = ["controller.ch_1.v", "controller.ch_2.v", "rotor.sensor_DE.x", "amplifier.axis_1.F"]
    a = simulate(system, stop_time=0.01, step_size=STEP, algorithm="jacobi", record=record)
    b = simulate(flat, stop_time=0.01, step_size=STEP, algorithm="jacobi", record=record)
    assert_allclose(b.values, a.values, rtol=0, atol=0)


def test_libcosim_and_jacobi_master_agree_on_hmbtr_levitation_to_1e9(hmbtr):
    theirs = run_libcosim_isolated(
        hmbtr,
        stop_time=STOP,
        step_size=STEP,
        record=RECORD,
        parameter_set="levitation",
        system_inputs={"exc_DE_x": 0.0, "exc_NDE_x": 0.0, "F_DE_x": 0.0, "F_NDE_x": 0.0, "speed": 0.0},
    )
    ours = simulate(
        load_system(hmbtr, parameter_set="levitation"),
        stop_time=STOP,
        step_size=STEP,
        algorithm="jacobi",
        record=RECORD,
    )
    n = round(STOP / STEP)
    assert theirs.names == tuple(RECORD)
    assert theirs.values.shape == (n, len(RECORD)) and ours.values.shape == (n + 1, len(RECORD))
    assert_allclose(theirs.time, ours.time[1:], rtol=0, atol=1e-12)
    # A real transient: starts at the offset, swings through the centre.
    for name in ("rotor.sensor_DE.x", "rotor.sensor_NDE.x", "rotor.AMB_DE.x", "rotor.AMB_NDE.x"):
        assert_allclose(ours[name][0], OFFSET, rtol=1e-12)
        assert ours[name].min() < 0 < ours[name].max()
    for i, name in enumerate(RECORD):
        scale = np.abs(ours[name][1:]).max()
        assert scale > 0.5 * OFFSET if name.startswith("rotor.") else scale > 0.5  # V: 8000 V/m * 1e-4 m
        assert_allclose(theirs.values[:, i], ours[name][1:], rtol=0, atol=1e-9 * scale, err_msg=name)


def _driven(tmp_path, fmus):
    """System input u [mm] -> (x 2 + 0.25, then mm -> m) -> gain -> accumulator."""
    units = (
        '<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
        '<ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>'
    )
    return write_ssd(
        tmp_path / "driven",
        [
            component(
                "g", fmus["Gain"], [connector("u", "input", unit="m"), connector("y", "output")], parameters={"k": 3.0}
            ),
            component("acc", fmus["Accumulator"], [connector("u", "input"), connector("y", "output")]),
        ],
        [connection("u", "g.u", factor=2.0, offset=0.25), connection("g.y", "acc.u")],
        system_connectors=[connector("u", "input", unit="mm")],
        units=units,
    )


def test_held_system_input_matches_a_constant_input_in_our_master(tmp_path, fmus):
    path = _driven(tmp_path, fmus)
    record = ["g.u", "g.y", "acc.y"]
    theirs = run_libcosim_isolated(path, stop_time=0.05, step_size=1e-3, record=record, system_inputs={"u": 0.5})
    ours = simulate(
        load_system(path),
        stop_time=0.05,
        step_size=1e-3,
        algorithm="jacobi",
        inputs={"u": lambda t: 0.5 + 0.0 * t},
        record=record,
    )
    assert_allclose(ours["g.u"], 1.25e-3, rtol=1e-15)  # (2 * 0.5 + 0.25) mm in m
    for i, name in enumerate(record):
        scale = np.abs(ours[name]).max()
        assert_allclose(theirs.values[:, i], ours[name][1:], rtol=0, atol=1e-12 * scale, err_msg=name)


def test_held_system_inputs_must_name_every_driving_input_and_only_inputs(tmp_path, fmus):
    system = load_system(_driven(tmp_path, fmus))
    with pytest.raises(WiringError, match=r"system input 'u' drives 'g\.u'.*system_inputs="):
        export_flat(system, tmp_path / "a", system_inputs={})
    with pytest.raises(WiringError, match=r"\['v'\] are not system inputs"):
        export_flat(system, tmp_path / "b", system_inputs={"u": 0.0, "v": 1.0})
