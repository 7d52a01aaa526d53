"""The co-simulation master on small FMUs whose answers are exactly known.

Ramp (y = t), Gain (y = k u, direct feedthrough) and Accumulator (x[n+1] = x[n] + h u[n]) give recurrences
the tests evaluate independently, so coupling delays are checked to the last bit (h = 1/8 s is exact in
binary). The two-mass oscillator is checked against the closed-form (matrix exponential) solution.
"""

from __future__ import annotations

import numpy as np
import pytest
from _ssp_helpers import GAIN_IO, component, connection, connector, write_ssd
from numpy.testing import assert_allclose, assert_array_equal
from scipy.linalg import expm

from orchestrator.errors import FmuError, FmuStepError, SspError, WiringError
from orchestrator.master import Master, execution_order, load_system, simulate
from orchestrator.results import read_csv

H = 0.125


def _chain(tmp_path, fmus, *, factor=None, offset=None, multiple=None):
    """Ramp -> Gain(k=2) -> Accumulator -> system output 'out'."""
    return write_ssd(tmp_path / "chain", [
        component("src", fmus["Ramp"], [connector("y", "output")]),
        component("g", fmus["Gain"], [connector("u", "input"), connector("y", "output")],
                  parameters={"k": 2.0}, multiple=multiple),
        component("acc", fmus["Accumulator"], [connector("u", "input"), connector("y", "output")]),
    ], [connection("src.y", "g.u"), connection("g.y", "acc.u", factor=factor, offset=offset),
        connection("acc.y", "out")], system_connectors=[connector("out", "output", unit="m")])


def _expected_chain(n_steps, *, gauss_seidel, factor=1.0, offset=0.0):
    t = np.arange(n_steps + 1) * H
    g = np.zeros(n_steps + 1)
    acc = np.zeros(n_steps + 1)
    for n in range(n_steps + 1):
        # Jacobi: the gain holds the ramp value of the previous communication point.
        g[n] = 2.0 * (t[n] if gauss_seidel else t[max(n - 1, 0)])
    u = factor * g + offset
    for n in range(n_steps):
        acc[n + 1] = acc[n] + H * (u[n + 1] if gauss_seidel else u[n])
    return t, g, acc


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_coupling_delay_is_one_macro_step_for_jacobi_and_none_for_gauss_seidel(tmp_path, fmus, algorithm):
    system = load_system(_chain(tmp_path, fmus))
    result = simulate(system, stop_time=1.0, step_size=H, algorithm=algorithm,
                      record=["src.y", "g.y", "acc.y", "out"])
    t, g, acc = _expected_chain(8, gauss_seidel=algorithm == "gauss_seidel")
    assert_array_equal(result.time, t)
    assert_array_equal(result["src.y"], t)
    assert_array_equal(result["g.y"], g)
    assert_array_equal(result["acc.y"], acc)
    assert_array_equal(result["out"], acc)


def test_gauss_seidel_orders_upstream_first_regardless_of_ssd_order(tmp_path, fmus):
    path = write_ssd(tmp_path / "rev", [
        component("acc", fmus["Accumulator"], [connector("u", "input"), connector("y", "output")]),
        component("g", fmus["Gain"], [connector("u", "input"), connector("y", "output")]),
        component("src", fmus["Ramp"], [connector("y", "output")]),
    ], [connection("src.y", "g.u"), connection("g.y", "acc.u")])
    assert execution_order(load_system(path)) == ("src", "g", "acc")


def test_linear_transformation_scales_and_offsets_the_connection(tmp_path, fmus):
    system = load_system(_chain(tmp_path, fmus, factor=0.5, offset=0.25))
    result = simulate(system, stop_time=1.0, step_size=H, algorithm="gauss_seidel", record=["acc.u", "acc.y"])
    _, g, acc = _expected_chain(8, gauss_seidel=True, factor=0.5, offset=0.25)
    assert_array_equal(result["acc.u"], 0.5 * g + 0.25)
    assert_array_equal(result["acc.y"], acc)


def test_unit_conversion_from_ssd_units_mm_to_m(tmp_path, fmus):
    units = ('<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
             '<ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>')
    path = write_ssd(tmp_path / "units", [
        component("src", fmus["Ramp"], [connector("y", "output", unit="m")]),
    ], [connection("src.y", "y_mm")], system_connectors=[connector("y_mm", "output", unit="mm")], units=units)
    result = simulate(load_system(path), stop_time=1.0, step_size=H)
    assert_allclose(result["y_mm"], 1000.0 * result.time, rtol=1e-15)


def test_multi_rate_component_steps_every_k_macro_steps_and_holds_its_output(tmp_path, fmus):
    path = write_ssd(tmp_path / "mr", [
        component("fast", fmus["Ramp"], [connector("y", "output")]),
        component("slow", fmus["Ramp"], [connector("y", "output")], multiple=3),
    ])
    result = simulate(load_system(path), stop_time=9 * H, step_size=H, record=["fast.y", "slow.y"])
    n = np.arange(10)
    assert_array_equal(result["fast.y"], n * H)
    # The slow ramp steps at n = 0, 3, 6, 9 over 3h; its output (of t_{n+3}) shows from row n+1 on.
    expected_slow = np.where(n == 0, 0.0, (3 * ((n - 1) // 3) + 3) * H)
    assert_array_equal(result["slow.y"], expected_slow)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_system_inputs_drive_components_from_callable_and_array(tmp_path, fmus, algorithm):
    path = write_ssd(tmp_path / "in", [
        component("g", fmus["Gain"], GAIN_IO, parameters={"k": 3.0}),
    ], [connection("u", "g.u"), connection("g.y", "y")],
        system_connectors=[connector("u", "input"), connector("y", "output")])
    system = load_system(path)
    t = np.arange(9) * H
    # A system input acts like an upstream source: one step late in Jacobi, current in Gauss-Seidel.
    seen = np.sin(t) if algorithm == "gauss_seidel" else np.sin(np.r_[t[0], t[:-1]])
    for given in (np.sin, np.sin(t)):
        result = simulate(system, stop_time=1.0, step_size=H, algorithm=algorithm, inputs={"u": given},
                          record=["u", "y"])
        assert_array_equal(result["u"], np.sin(t))
        assert_allclose(result["y"], 3.0 * seen, rtol=1e-15)
    with Master(system, step_size=H, algorithm=algorithm) as master:
        master.set_system_inputs([0.0])
        master.initialize(0.0)
        y = master.run(8, inputs=np.sin(t)[:, None])
        assert_allclose(y[:, 0], 3.0 * seen, rtol=1e-15)


def test_two_mass_oscillator_converges_to_the_closed_form_at_first_order(tmp_path, fmus):
    """m1 = 1 kg, k1 = 40 N/m, m2 = 2 kg, k2 = 10 N/m, coupling spring 20 N/m, x1(0) = 10 mm.

    Each mass is exact for a constant force over a step, so the error is the zero-order hold of the
    coupling force: first order in h for both schemes (Gauss-Seidel updates one side without delay).
    """
    path = write_ssd(tmp_path / "osc", [
        component("m1", fmus["MassSpring"], [connector("f", "input"), connector("x", "output")],
                  parameters={"m": 1.0, "k": 40.0, "x0": 0.01}),
        component("m2", fmus["MassSpring"], [connector("f", "input"), connector("x", "output")],
                  parameters={"m": 2.0, "k": 10.0}),
        component("s", fmus["Spring"], [connector("x_a", "input"), connector("x_b", "input"),
                                        connector("f_a", "output"), connector("f_b", "output")],
                  parameters={"k": 20.0}),
    ], [connection("m1.x", "s.x_a"), connection("m2.x", "s.x_b"), connection("s.f_a", "m1.f"),
        connection("s.f_b", "m2.f")])
    system = load_system(path)
    mass, stiff = np.diag([1.0, 2.0]), np.array([[60.0, -20.0], [-20.0, 30.0]])
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(mass, stiff), np.zeros((2, 2))]])
    errors = {}
    for algorithm in ("jacobi", "gauss_seidel"):
        for h in (2e-3, 1e-3):
            r = simulate(system, stop_time=1.0, step_size=h, algorithm=algorithm, record=["m1.x", "m2.x"])
            ref = np.array([(expm(a * t) @ [0.01, 0.0, 0.0, 0.0])[:2] for t in r.time[::50]])
            errors[algorithm, h] = np.abs(r.values[::50] - ref).max() / 0.01
    for algorithm in ("jacobi", "gauss_seidel"):
        assert errors[algorithm, 1e-3] < 0.03
        assert_allclose(errors[algorithm, 2e-3] / errors[algorithm, 1e-3], 2.0, rtol=0.1)


def test_reset_and_rerun_reproduce_the_first_run(tmp_path, fmus):
    system = load_system(_chain(tmp_path, fmus))
    with Master(system, step_size=H) as master:
        master.initialize(0.0)
        first = master.run(8)
        master.reset()
        master.initialize(0.0)
        assert_array_equal(master.run(8), first)


# ------------------------------------------------------------------------------------------ wiring
def test_missing_fmu_file_is_reported_with_component(tmp_path, fmus):
    path = write_ssd(tmp_path / "missing", [component("ghost", "nowhere/Ghost.fmu", [])])
    with pytest.raises(FmuError, match=r"component 'ghost': FMU file not found: .*Ghost\.fmu"):
        load_system(path)


def test_connector_not_in_fmu_names_component_and_connector(tmp_path, fmus):
    path = write_ssd(tmp_path / "noconn", [component("g", fmus["Gain"], [connector("zz", "input")])])
    with pytest.raises(WiringError, match=r"component 'g'.*no variable 'zz'"):
        load_system(path)


def test_connection_to_undeclared_connector_is_an_ssp_error(tmp_path, fmus):
    path = write_ssd(tmp_path / "undecl", [component("src", fmus["Ramp"], [connector("y", "output")]),
                                           component("g", fmus["Gain"], [])],
                     [connection("src.y", "g.u")])
    with pytest.raises(SspError, match=r"connection src\.y -> g\.u: component 'g' has no connector 'u'"):
        load_system(path)


def test_causality_mismatch_is_refused(tmp_path, fmus):
    path = write_ssd(tmp_path / "caus", [component("g", fmus["Gain"], [connector("u", "output")])])
    with pytest.raises(WiringError, match=r"component 'g' connector 'u'.*kind 'output'.*causality 'input'"):
        load_system(path)


def test_type_mismatch_between_connectors_is_refused(tmp_path, fmus):
    path = write_ssd(tmp_path / "type", [
        component("src", fmus["Ramp"], [connector("y", "output")]),
    ], [connection("src.y", "flag")], system_connectors=[connector("flag", "output", type_="Boolean")])
    with pytest.raises(WiringError, match=r"connection src\.y -> flag: type mismatch Real -> Boolean"):
        load_system(path)


def test_unit_mismatch_is_refused(tmp_path, fmus):
    path = write_ssd(tmp_path / "unit", [
        component("m", fmus["MassSpring"], [connector("f", "input"), connector("x", "output")]),
    ], [connection("m.x", "m.f")])
    with pytest.raises(WiringError, match=r"connection m\.x -> m\.f: unit mismatch 'm' -> 'N'"):
        load_system(path)


def test_ssd_unit_differing_from_fmu_unit_is_refused(tmp_path, fmus):
    path = write_ssd(tmp_path / "unit2",
                     [component("src", fmus["Ramp"], [connector("y", "output", unit="s")])])
    with pytest.raises(WiringError, match=r"component 'src' connector 'y': SSD unit 's'.*FMU unit 'm'"):
        load_system(path)


def test_algebraic_loop_is_refused_for_gauss_seidel_and_named(tmp_path, fmus):
    path = write_ssd(tmp_path / "loop", [
        component("a", fmus["Gain"], [connector("u", "input"), connector("y", "output")]),
        component("b", fmus["Gain"], [connector("u", "input"), connector("y", "output")]),
    ], [connection("a.y", "b.u"), connection("b.y", "a.u")])
    system = load_system(path)
    with pytest.raises(WiringError, match=r"algebraic loop.*a\.y -> b\.y -> a\.y"):
        Master(system, step_size=H, algorithm="gauss_seidel")
    # Jacobi breaks the loop with its one-step delay: it runs.
    assert simulate(system, stop_time=1.0, step_size=H, record=["a.y"]).values.shape == (9, 1)


def test_loop_through_an_integrator_is_ordered(tmp_path, fmus):
    """acc -> gain(k=-1) -> acc: the accumulator has no feedthrough, runs first, x[n+1] = (1 - h) x[n]."""
    path = write_ssd(tmp_path / "fb", [
        component("g", fmus["Gain"], GAIN_IO, parameters={"k": -1.0}),
        component("acc", fmus["Accumulator"], [connector("u", "input"), connector("y", "output")],
                  parameters={"x0": 1.0}),
    ], [connection("acc.y", "g.u"), connection("g.y", "acc.u")])
    system = load_system(path)
    assert execution_order(system) == ("acc", "g")
    result = simulate(system, stop_time=1.0, step_size=H, algorithm="gauss_seidel", record=["acc.y"])
    assert_allclose(result["acc.y"], (1.0 - H) ** np.arange(9), rtol=1e-15)


# ------------------------------------------------------------------------------------------- failures
def test_fmi2_error_names_component_function_time_and_leaves_partial_results(tmp_path, fmus):
    path = write_ssd(tmp_path / "fail", [component("bad", fmus["Failing"], [connector("y", "output")])],
                     [connection("bad.y", "y")], system_connectors=[connector("y", "output")])
    out = tmp_path / "partial.csv"
    with pytest.raises(FmuStepError, match=r"component 'bad': fmi2DoStep returned fmi2(Error|Fatal) "
                       r"at t=0\.5 s.*results up to t=0\.5 s are in .*partial\.csv"):
        simulate(load_system(path), stop_time=1.0, step_size=H, result_file=out)
    partial = read_csv(out)
    assert_array_equal(partial.time, np.arange(5) * H)
    assert_array_equal(partial["y"], np.arange(5) * H)


def test_nan_output_names_component_connector_and_time(tmp_path, fmus):
    path = write_ssd(tmp_path / "nan", [component("src", fmus["NanSource"], [connector("y", "output")])],
                     [connection("src.y", "y")], system_connectors=[connector("y", "output")])
    out = tmp_path / "nan.csv"
    with pytest.raises(FmuStepError, match=r"component 'src', connector 'y' is nan at t=0\.5 s"):
        simulate(load_system(path), stop_time=1.0, step_size=H, result_file=out)
    assert_array_equal(read_csv(out).time, np.arange(4) * H)


def test_discard_stops_cleanly_at_the_last_completed_point(tmp_path, fmus):
    path = write_ssd(tmp_path / "disc", [component("d", fmus["Failing"], [connector("y", "output")],
                                                   bindings="")], [connection("d.y", "y")],
                     system_connectors=[connector("y", "output")])
    system = load_system(path, overrides={"d.discard": "true"})
    result = simulate(system, stop_time=1.0, step_size=H)
    assert "fmi2Discard" in result.stopped_early and "'d'" in result.stopped_early
    assert_array_equal(result.time, np.arange(5) * H)
    assert_array_equal(result["y"], np.arange(5) * H)


def test_system_simulator_follows_the_experiment_protocol_and_reuses_instances(tmp_path, fmus):
    import pickle

    from orchestrator.master import SystemSimulator

    path = write_ssd(tmp_path / "sim", [
        component("g", fmus["Gain"], GAIN_IO, parameters={"k": 3.0}),
    ], [connection("u", "g.u"), connection("g.y", "y")],
        system_connectors=[connector("u", "input"), connector("y", "output")])
    sim = SystemSimulator(str(path), overrides=(("g.k", 4.0),), algorithm="gauss_seidel")
    sim = pickle.loads(pickle.dumps(sim))
    assert sim.inputs == ("u",) and sim.outputs == ("y",)
    u = np.linspace(0.0, 1.0, 9)
    for _ in range(2):
        out = sim({"u": u}, step_size=H, n_steps=8, outputs=["y"])
        assert_allclose(out["y"], 4.0 * u, rtol=1e-15)


def test_master_reset_after_fatal_instantiates_the_failed_fmu_anew(tmp_path, fmus):
    path = write_ssd(tmp_path / "fatal", [component("bad", fmus["Failing"], [connector("y", "output")]),
                                          component("src", fmus["Ramp"], [connector("y", "output")])],
                     [connection("bad.y", "y")], system_connectors=[connector("y", "output")])
    with Master(load_system(path), step_size=H) as master:
        master.initialize(0.0)
        with pytest.raises(FmuStepError, match="fmi2Fatal at t=0.5 s"):
            master.run(8)
        assert master.n == 4
        master.reset()
        master.initialize(0.0)
        assert_array_equal(master.run(4)[:, 0], np.arange(5) * H)
