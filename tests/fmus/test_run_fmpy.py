"""The built FMUs run standalone in FMPy and give the physics modules' numbers."""

import contextlib
import io

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from numpy.testing import assert_allclose

from fmus.amplifier import AmplifierActuator, AmplifierParameters
from fmus.controller import ControllerParameters, SampledController
from fmus.rotor.linear import zoh_discretize

H = 1e-4


def _simulate(fmu, inputs: dict, outputs, *, stop_time, start_values=None):
    names = ["time", *inputs]
    rows = [(0.0, *inputs.values()), (stop_time, *inputs.values())]
    signal = np.array(rows, dtype=[(n, float) for n in names])
    with contextlib.redirect_stdout(io.StringIO()):  # FMPy warns about unconnected inputs on stdout
        return simulate_fmu(
            str(fmu),
            stop_time=stop_time,
            step_size=H,
            output_interval=H,
            input=signal,
            output=list(outputs),
            start_values=start_values or {},
        )


def test_amplifier_fmu_equals_physics(built_fmus):
    res = _simulate(
        built_fmus["amplifier"],
        {"axis_1.u": 0.4, "axis_1.x": 2e-5},
        ["axis_1.F", "axis_1.i_c"],
        stop_time=2e-3,
        start_values={"bias_current": 0.8},
    )
    model = AmplifierActuator(AmplifierParameters(bias_current=0.8), 1)
    force = [model.force([2e-5])[0]]
    for _ in range(len(res) - 1):
        model.step([0.4], H)
        force.append(model.force([2e-5])[0])
    assert_allclose(res["axis_1.F"], force, rtol=1e-12)


def test_controller_fmu_equals_physics(built_fmus):
    res = _simulate(
        built_fmus["controller"],
        {"ch_1.y": 3e-6, "ch_2.y": -1e-6, "ch_2.exc": 0.05},
        ["ch_1.u", "ch_2.u", "ch_1.v"],
        stop_time=4e-3,
    )
    c = SampledController(ControllerParameters())
    c.y[:2] = [3e-6, -1e-6]
    c.exc[1] = 0.05
    ref = [c.outputs()[:2].copy()]
    for k in range(len(res) - 1):
        c.do_step(k * H, H)
        ref.append(c.outputs()[:2].copy())
    ref = np.array(ref)
    assert_allclose(res["ch_1.u"], ref[:, 0], rtol=1e-12, atol=1e-15)
    assert_allclose(res["ch_2.u"], ref[:, 1], rtol=1e-12, atol=1e-15)
    assert_allclose(res["ch_1.v"], 8000.0 * 3e-6, rtol=1e-12)


def test_rotor_fmu_equals_exact_zoh_and_starts_from_the_initial_offset(built_fmus, rotor_model):
    speed = 300.0
    res = _simulate(
        built_fmus["rotor"],
        {"AMB_DE.Fx": 1.0, "AMB_NDE.Fx": -0.5, "speed": speed},
        rotor_model.outputs,
        stop_time=5e-3,
        start_values={"initial.AMB_DE.x": 1e-4},
    )
    Ad, Bd = zoh_discretize(rotor_model.A(speed), rotor_model.B, H)
    x = np.array([1e-4, 0.0, 0.0, 0.0])
    ref = [rotor_model.C @ x]
    for _ in range(len(res) - 1):
        x = Ad @ x + Bd @ [1.0, -0.5]
        ref.append(rotor_model.C @ x)
    ref = np.array(ref)
    for k, name in enumerate(rotor_model.outputs):
        assert_allclose(res[name], ref[:, k], rtol=1e-10, atol=1e-15)


def _slave(fmu, instance_name, where):
    """An FMU2Slave of ``fmu`` unpacked into ``where`` (a test's tmp_path: nothing left in the temp folder)."""
    md = read_model_description(str(fmu))
    unzipdir = extract(str(fmu), unzipdir=str(where / instance_name))
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=instance_name,
    )
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return slave, vr


def _run_amp(slave, vr, u, n=10):
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.setReal([vr["axis_1.u"]], [u])
    for k in range(n):
        slave.doStep(k * H, H)
    value = slave.getReal([vr["axis_1.i_c"]])[0]
    slave.terminate()
    return value


def test_instantiate_free_instantiate_again_gives_the_same_result(built_fmus, tmp_path):
    # FMPy unloads the shared library in freeInstance, so the second life needs a fresh FMU2Slave: this is
    # the load -> instantiate -> free -> unload -> load -> instantiate cycle of a master re-running a system.
    slave, vr = _slave(built_fmus["amplifier"], "a", tmp_path / "first")
    first = _run_amp(slave, vr, 0.3)
    slave.freeInstance()
    slave, vr = _slave(built_fmus["amplifier"], "a", tmp_path / "second")
    second = _run_amp(slave, vr, 0.3)
    slave.freeInstance()
    assert_allclose(second, first, rtol=0, atol=0)
    assert_allclose(first, 0.6 * 0.3 * (1 - np.exp(-2 * np.pi * 1350 * 10 * H)), rtol=1e-12)


def test_two_instances_in_one_process_keep_separate_states(built_fmus, tmp_path):
    a, vr = _slave(built_fmus["amplifier"], "a", tmp_path)
    b, _ = _slave(built_fmus["amplifier"], "b", tmp_path)
    for s in (a, b):
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
    a.setReal([vr["axis_1.u"]], [0.5])
    b.setReal([vr["axis_1.u"]], [-0.25])
    for k in range(5):
        a.doStep(k * H, H)
        b.doStep(k * H, H)
    ia, ib = a.getReal([vr["axis_1.i_c"]])[0], b.getReal([vr["axis_1.i_c"]])[0]
    for s in (a, b):
        s.terminate()
        s.freeInstance()
    assert_allclose(ia / ib, -2.0, rtol=1e-12)


def test_controller_law_and_switches_are_set_from_string_and_boolean_parameters(built_fmus):
    import json

    law = json.dumps({"kind": "siso", "channels": [4], "blocks": [{"type": "gain", "k": 2.5}]})
    res = _simulate(
        built_fmus["controller"],
        {"ch_4.y": 1e-5, "ch_1.y": 1e-5},
        ["ch_4.u", "ch_1.u"],
        stop_time=1e-3,
        start_values={"law": law, "quantization": False, "sensor_gain": 1000.0},
    )
    # Sampled-data convention: u = 0 until the first step has taken the first sample (docs/fmus.md).
    assert res["ch_4.u"][0] == 0.0
    assert_allclose(res["ch_4.u"][1:], -2.5 * 1000.0 * 1e-5, rtol=1e-12)
    assert_allclose(res["ch_1.u"], 0.0, atol=0)


def test_amplifier_linear_force_law_is_selected_by_its_string_parameter(built_fmus):
    from fmus.amplifier import linear_gains

    res = _simulate(
        built_fmus["amplifier"],
        {"axis_3.x": 1e-4},
        ["axis_3.F"],
        stop_time=1e-3,
        start_values={"force_law": "linear"},
    )
    k_x = linear_gains(AmplifierParameters())[1]
    assert_allclose(res["axis_3.F"], -k_x * 1e-4, rtol=1e-12)  # bias only: F = -k_x x exactly
