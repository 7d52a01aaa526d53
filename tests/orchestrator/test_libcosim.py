"""Our Jacobi master against libcosim (an independent C++ master) on the same SSP system.

libcosim runs in a subprocess (a crash there must not take the test session down). Both masters couple
by Jacobi and call the same FMUs with the same step, so the trajectories must agree to rounding: 1e-9
relative (of the signal's peak) is far above double rounding and far below any coupling-order effect.
"""

from __future__ import annotations

import pytest
from _ssp_helpers import GAIN_IO, component, connection, connector, write_ssd
from numpy.testing import assert_allclose

from orchestrator.errors import WiringError
from orchestrator.libcosim import export_flat, run_libcosim_isolated, step_size_ns
from orchestrator.master import load_system, simulate


def _oscillator(tmp_path, fmus):
    """Two masses and a coupling spring, plus a ramp -> gain -> accumulator chain with a transformation;
    system outputs carry a mm conversion that libcosim never sees (recorded from their sources)."""
    units = ('<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
             '<ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>')
    return write_ssd(tmp_path / "osc", [
        component("m1", fmus["MassSpring"], [connector("f", "input"), connector("x", "output")],
                  parameters={"m": 1.0, "k": 40.0, "x0": 0.01}),
        component("m2", fmus["MassSpring"], [connector("f", "input"), connector("x", "output")],
                  parameters={"m": 2.0, "k": 10.0}),
        component("s", fmus["Spring"], [connector("x_a", "input"), connector("x_b", "input"),
                                        connector("f_a", "output"), connector("f_b", "output")],
                  parameters={"k": 20.0}),
        component("src", fmus["Ramp"], [connector("y", "output")], parameters={"slope": 0.5}),
        component("g", fmus["Gain"], GAIN_IO, parameters={"k": 3.0}),
        component("acc", fmus["Accumulator"], [connector("u", "input"), connector("y", "output")]),
    ], [connection("m1.x", "s.x_a"), connection("m2.x", "s.x_b"), connection("s.f_a", "m1.f"),
        connection("s.f_b", "m2.f"), connection("src.y", "g.u"),
        connection("g.y", "acc.u", factor=0.5, offset=0.1),
        connection("m1.x", "x1_mm"), connection("m2.x", "x2")],
        system_connectors=[connector("x1_mm", "output", unit="mm"), connector("x2", "output", unit="m")],
        units=units)


def test_libcosim_and_jacobi_master_agree_to_1e9(tmp_path, fmus):
    path = _oscillator(tmp_path, fmus)
    record = ["x1_mm", "x2", "s.f_a", "acc.y", "g.y"]
    theirs = run_libcosim_isolated(path, stop_time=0.5, step_size=1e-3, record=record)
    ours = simulate(load_system(path), stop_time=0.5, step_size=1e-3, algorithm="jacobi", record=record)
    assert theirs.values.shape == (500, 5)
    assert_allclose(theirs.time, ours.time[1:], rtol=0, atol=1e-12)
    for i, name in enumerate(record):
        scale = abs(ours[name]).max()
        assert scale > 0
        assert_allclose(theirs.values[:, i], ours[name][1:], rtol=0, atol=1e-9 * scale, err_msg=name)


def test_exported_flat_system_is_valid_ssp_and_runs_the_same(tmp_path, fmus):
    original = load_system(_oscillator(tmp_path, fmus))
    flat = load_system(export_flat(original, tmp_path / "flat"))
    assert flat.outputs == () and len(flat.links) == 6
    record = ["m1.x", "acc.u", "acc.y"]
    a = simulate(original, stop_time=0.1, step_size=1e-3, record=record)
    b = simulate(flat, stop_time=0.1, step_size=1e-3, record=record)
    assert_allclose(b.values, a.values, rtol=0, atol=0)


def test_export_refuses_system_inputs_and_step_multiples(tmp_path, fmus):
    driven = write_ssd(tmp_path / "in", [
        component("g", fmus["Gain"], [connector("u", "input"), connector("y", "output")]),
    ], [connection("u", "g.u")], system_connectors=[connector("u", "input")])
    with pytest.raises(WiringError, match=r"system input 'u' drives 'g\.u'; libcosim cannot drive"):
        export_flat(load_system(driven), tmp_path / "out1")
    slow = write_ssd(tmp_path / "mr", [component("r", fmus["Ramp"], [connector("y", "output")], multiple=2)])
    with pytest.raises(WiringError, match=r"component 'r' has step multiple 2"):
        export_flat(load_system(slow), tmp_path / "out2")


def test_step_size_must_be_whole_nanoseconds():
    assert step_size_ns(2e-4) == 200_000
    with pytest.raises(WiringError, match="not a whole number of nanoseconds"):
        step_size_ns(1.5e-10)
