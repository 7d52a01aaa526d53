"""``axis_k.F_mean``: the actuator force averaged over the communication step just taken.

(a) linear law, step in ``u``: the closed-form average of the first-order current response;
(b) push-pull law: a fine quadrature of eq. 17 along a tight ``solve_ivp`` solution of the voltage-bounded
current ODE, written out here, with and without voltage saturation (both branches of the current loop);
(c) the pythonfmu FMU (through FMPy) against the analytic read-after-step model of
``orchestrator.linear_providers`` (linear regime), to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad, solve_ivp

from fmus.amplifier import AmplifierActuator, AmplifierParameters

H = 2e-4  # s, the HMBTR communication step
MU0 = 4e-7 * math.pi


def test_linear_law_mean_is_the_closed_form_average_of_the_first_order_response():
    """u steps from 0 to u0 at t = 0 (x held): i_c(t) = k_a u0 (1 - e^{-omega t}), so over [t_n, t_n + h]
    mean i_c = k_a u0 (1 - (e^{-omega t_n} - e^{-omega t_{n+1}}) / (omega h)) and
    F_mean = k_i mean i_c - k_x x (Table 8 measured gains as overrides: independent of the force law)."""
    k_i, k_x = 2.62445, -455.33
    p = AmplifierParameters().with_(force_law="linear", current_gain=k_i, position_stiffness=k_x,
                                    coil_current_min=-3.75)
    amp = AmplifierActuator(p, 2)
    u0, x0, n = np.array([0.8, -0.5]), np.array([1e-4, -2e-4]), 12
    assert_allclose(amp.mean_force(x0), amp.force(x0), rtol=0, atol=0)  # before the first step
    omega = 2 * math.pi * p.bandwidth_hz
    got, end = [], []
    for _ in range(n):
        amp.step(u0, H)
        got.append(amp.mean_force(x0))
        end.append(amp.force(x0))
    t = H * np.arange(n + 1)
    decay = (np.exp(-omega * t[:-1]) - np.exp(-omega * t[1:])) / (omega * H)
    expected = k_i * p.amplifier_gain * u0 * (1 - decay[:, None]) - k_x * x0
    assert_allclose(got, expected, rtol=1e-12)
    # the mean lags the end-of-step force by about half a step while the current moves
    assert abs(got[0][0] - end[0][0]) > 0.2 * abs(end[0][0])


def _reference_forces(p: AmplifierParameters, L: float, i0, u: float, x: float, h: float):
    """``((1/h) int_0^h F ds, F(h))`` [N]: eq. 17 at currents from solve_ivp (DOP853, rtol 1e-12) of
    di/dt = clip(omega (i* - i), (-V - R i)/L, (V - R i)/L), integrated by quad (epsrel 1e-12)."""
    omega = 2 * math.pi * p.bandwidth_hz
    target = np.clip(p.bias_current + np.array([1.0, -1.0]) * p.amplifier_gain * u,
                     p.coil_current_min, p.coil_current_max)
    V, R = p.supply_voltage, p.coil_resistance

    def rhs(_, i):
        return np.clip(omega * (target - i), (-V - R * i) / L, (V - R * i) / L)

    sol = solve_ivp(rhs, (0.0, h), np.asarray(i0, float), method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)
    assert sol.success
    c = p.derating * math.cos(p.pole_angle) * MU0 * p.turns**2 * p.pole_area
    lfe = p.iron_path_length / p.relative_permeability
    d1, d2 = (2 * (p.air_gap - x) + lfe) ** 2, (2 * (p.air_gap + x) + lfe) ** 2

    def force(s):
        i1, i2 = sol.sol(s)
        return c * i1 * i1 / d1 - c * i2 * i2 / d2

    val, _ = quad(force, 0.0, h, epsabs=0.0, epsrel=1e-12, limit=200)
    return val / h, force(h)


@pytest.mark.parametrize(
    ("params", "u_max", "saturated"),
    [
        ({}, 0.6, False),  # exponential branch only: F_mean in closed form, round-off agreement
        ({"supply_voltage": 12.0, "coil_resistance": 2.0}, 4.0, True),  # voltage-limited slew: RK4 branch
    ],
    ids=["exponential", "voltage_limited"],
)
def test_nonlinear_law_mean_equals_quadrature_of_the_force_over_the_step(params, u_max, saturated):
    """Random u and x per step (x held over the step); each step is compared from the model's own currents at
    its start, so the reference measures the mean-force rule of that step alone."""
    L = 4.4e-3  # H, set explicitly: the reference does not use the magnetic-circuit inductance
    p = AmplifierParameters().with_(coil_inductance=L, **params)
    rng = np.random.default_rng(3)
    n = 25
    u = rng.uniform(-u_max, u_max, n)
    x = rng.uniform(-2e-4, 2e-4, n)
    amp = AmplifierActuator(p, 1)
    omega = 2 * math.pi * p.bandwidth_hz
    got, ref, end, end_ref, limited = [], [], [], [], 0
    for k in range(n):
        i0 = amp.currents[:, 0].copy()
        target = np.clip(p.bias_current + np.array([1.0, -1.0]) * p.amplifier_gain * u[k],
                         p.coil_current_min, p.coil_current_max)
        # the slope at the step's start already exceeds the supply bound: a voltage-limited step
        slope, V, R = omega * (target - i0), p.supply_voltage, p.coil_resistance
        limited += bool(np.any((slope > (V - R * i0) / L) | (slope < (-V - R * i0) / L)))
        mean_ref, f_ref = _reference_forces(p, L, i0, u[k], x[k], H)
        ref.append(mean_ref)
        end_ref.append(f_ref)
        amp.step(np.array([u[k]]), H)
        got.append(amp.mean_force(np.array([x[k]]))[0])
        end.append(amp.force(np.array([x[k]]))[0])
    got, ref, end, end_ref = map(np.array, (got, ref, end, end_ref))
    scale = np.max(np.abs(ref))
    # the mean is not the end-of-step force: what is being checked is far above the tolerances below
    assert np.max(np.abs(end - ref)) > 0.05 * scale
    if saturated:
        assert limited >= n // 3
        # The two integrals are extra states of the RK4 sub-steps (0.05/omega) of the current, so they carry
        # the sub-steps' own error (largest where the slew limit ends inside a sub-step). Measured: mean
        # 4.4e-6 of the force scale, end-of-step force 7.3e-6; both 4 decades below the coupling error.
        own = np.max(np.abs(end - end_ref))
        assert np.max(np.abs(got - ref)) <= 1e-5 * scale
        assert np.max(np.abs(got - ref)) <= 1.0 * own
    else:
        assert limited == 0
        # closed form on the exponential: limited by the reference's own accuracy (dense output + quad)
        assert np.max(np.abs(got - ref)) <= 1e-11 * scale
        assert np.max(np.abs(end - end_ref)) <= 1e-11 * scale


def test_pythonfmu_mean_force_equals_the_linear_provider(tmp_path):
    """pythonfmu FMU through FMPy vs ``orchestrator.linear_providers`` (H3b's ``axis_k.F_mean`` row of the
    amplifier model: ``k_i [g i_{n+1} + (1 - g) k_a u_n] - k_x x_n``), linear law, symmetric current limits,
    |u| <= 1 V (neither current nor voltage limits reached): equal to 1e-12 of the force scale."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from fmus.build import build_fmu
    from orchestrator.linear_providers import PROVIDERS

    fmu = build_fmu("amplifier", tmp_path)
    params = {"force_law": "linear", "current_gain": 2.62445, "position_stiffness": -455.33,
              "coil_current_min": -3.75}
    model = PROVIDERS["amplifier"].build(params, H, fmu)
    assert "axis_1.F_mean" in model.outputs

    rng = np.random.default_rng(7)
    n = 60
    u = rng.uniform(-1.0, 1.0, (n, 4))  # V
    x = rng.uniform(-2e-4, 2e-4, (n, 4))  # m
    inputs = {f"axis_{a + 1}.{q}": (a, q) for a in range(4) for q in ("u", "x")}

    # analytic model, read-after-step form: s_{k+1} = A s_k + B v_k, y_{k+1} = C s_{k+1} + D v_k
    s = np.zeros(model.A.shape[0])
    y_lin = []
    for k in range(n):
        v = np.array([(u if inputs[name][1] == "u" else x)[k, inputs[name][0]] for name in model.inputs])
        s = model.A @ s + model.B @ v
        y_lin.append(model.C @ s + model.D @ v)
    rows = [model.outputs.index(f"axis_{a + 1}.F_mean") for a in range(4)]
    rows_f = [model.outputs.index(f"axis_{a + 1}.F") for a in range(4)]
    lin = np.array(y_lin)[:, rows]

    unzip = extract(str(fmu), unzipdir=str(tmp_path / "unzipped"))
    md = read_model_description(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="amp")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setString([vr["force_law"]], ["linear"])
        slave.setReal([vr[k] for k in params if k != "force_law"], [params[k] for k in params if k != "force_law"])
        slave.exitInitializationMode()
        names = [f"axis_{a + 1}.F_mean" for a in range(4)]
        fm = []
        for k in range(n):
            slave.setReal([vr[name] for name in inputs],
                          [(u if q == "u" else x)[k, a] for a, q in inputs.values()])
            slave.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            fm.append(slave.getReal([vr[name] for name in names]))
        # direct feedthrough of x only: a new x after the step moves F_mean by -k_x dx at once
        slave.setReal([vr["axis_3.x"]], [x[-1, 2] + 1e-4])
        moved = slave.getReal([vr["axis_3.F_mean"]])[0] - fm[-1][2]
        slave.terminate()
    finally:
        slave.freeInstance()
    fm = np.array(fm)
    assert_allclose(moved, 455.33 * 1e-4, rtol=1e-9)
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["axis_3.F_mean"] == {"axis_3.x"}
    assert md.modelVariables[[v.name for v in md.modelVariables].index("axis_3.F_mean")].unit == "N"
    scale = np.max(np.abs(lin))
    assert np.max(np.abs(np.array(y_lin)[:, rows_f] - lin)) > 0.05 * scale  # F_mean is not F here either
    assert np.max(np.abs(fm - lin)) <= 1e-12 * scale
