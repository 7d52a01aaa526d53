"""The analytic Jacobi loop model equals a step-by-step Jacobi loop over the same components."""

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from orchestrator.linear_system import (
    DiscreteComponent,
    LinearConnection,
    frequency_response,
    interconnect_jacobi,
)


def _random_component(rng, name, n, m, p, *, feedthrough):
    A = rng.normal(size=(n, n))
    A *= 0.9 / max(abs(np.linalg.eigvals(A)))
    D = rng.normal(size=(p, m)) if feedthrough else np.zeros((p, m))
    return DiscreteComponent(name, A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), D,
                             tuple(f"u{i}" for i in range(m)), tuple(f"y{i}" for i in range(p)))


def _jacobi_loop(plant, ctrl, e, k_fb):
    """Reference: what a Jacobi master does with FMUs in read-after-step form."""
    xp, xc = np.zeros(plant.A.shape[0]), np.zeros(ctrl.A.shape[0])
    up, uc = np.zeros(len(plant.inputs)), np.zeros(len(ctrl.inputs))
    yp = plant.C @ xp + plant.D @ up
    yc = ctrl.C @ xc + ctrl.D @ uc
    rec = []
    for k in range(len(e)):
        rec.append(yp[0])                   # system output recorded at t_k
        up = yc + np.array([e[k], 0.0])     # exc added to controller output
        uc = k_fb * yp
        xp, xc = plant.A @ xp + plant.B @ up, ctrl.A @ xc + ctrl.B @ uc
        yp, yc = plant.C @ xp + plant.D @ up, ctrl.C @ xc + ctrl.D @ uc
    return np.array(rec)


def test_jacobi_state_space_matches_step_by_step_loop_with_feedthrough():
    rng = np.random.default_rng(1)
    plant = _random_component(rng, "plant", 4, 2, 2, feedthrough=False)
    ctrl = _random_component(rng, "ctrl", 3, 2, 2, feedthrough=True)
    k_fb = -0.2
    conns = [LinearConnection(("plant", f"y{i}"), ("ctrl", f"u{i}"), k_fb) for i in range(2)]
    conns += [LinearConnection(("ctrl", f"y{i}"), ("plant", f"u{i}")) for i in range(2)]
    sys = interconnect_jacobi([plant, ctrl], conns, system_inputs={"exc": [(("plant", "u0"), 1.0)]},
                              system_outputs={"out": (("plant", "y0"), 1.0)}, step_size=1e-3)
    e = rng.normal(size=300)
    ref = _jacobi_loop(plant, ctrl, e, k_fb)
    _, y = control.forced_response(sys, T=np.arange(300) * 1e-3, U=e)
    assert_allclose(y, ref, rtol=1e-10, atol=1e-10)


def test_frequency_response_matches_python_control():
    rng = np.random.default_rng(2)
    c = _random_component(rng, "c", 5, 2, 3, feedthrough=True)
    sys = control.ss(c.A, c.B, c.C, c.D, 1e-4)
    f = np.array([1.0, 100.0, 1234.0, 4000.0])
    ours = frequency_response(sys, f)
    ref = np.moveaxis(sys.frequency_response(2 * np.pi * f).fresp, -1, 0)
    assert_allclose(ours, ref, rtol=1e-10)


def _gauss_seidel_loop(plant, ctrl, e, k_fb):
    """Reference: plant steps first (inputs from t_k outputs), then ctrl with the plant's new outputs."""
    xp, xc = np.zeros(plant.A.shape[0]), np.zeros(ctrl.A.shape[0])
    up, uc = np.zeros(len(plant.inputs)), np.zeros(len(ctrl.inputs))
    yp = plant.C @ xp + plant.D @ up
    yc = ctrl.C @ xc + ctrl.D @ uc
    rec = [yp[0]]
    for k in range(len(e) - 1):
        up = yc + np.array([e[k + 1], 0.0])   # system input of t_{k+1}
        xp = plant.A @ xp + plant.B @ up
        yp = plant.C @ xp + plant.D @ up
        uc = k_fb * yp
        xc = ctrl.A @ xc + ctrl.B @ uc
        yc = ctrl.C @ xc + ctrl.D @ uc
        rec.append(yp[0])
    return np.array(rec)


def test_gauss_seidel_state_space_matches_step_by_step_loop():
    from orchestrator.linear_system import interconnect_gauss_seidel

    rng = np.random.default_rng(4)
    plant = _random_component(rng, "plant", 4, 2, 2, feedthrough=True)
    ctrl = _random_component(rng, "ctrl", 3, 2, 2, feedthrough=True)
    k_fb = -0.02
    conns = [LinearConnection(("plant", f"y{i}"), ("ctrl", f"u{i}"), k_fb) for i in range(2)]
    conns += [LinearConnection(("ctrl", f"y{i}"), ("plant", f"u{i}")) for i in range(2)]
    sys = interconnect_gauss_seidel([plant, ctrl], conns, order=["plant", "ctrl"],
                                    system_inputs={"exc": [(("plant", "u0"), 1.0)]},
                                    system_outputs={"out": (("plant", "y0"), 1.0)}, step_size=1e-3)
    e = rng.normal(size=300)
    e[0] = 0.0  # the reference starts from rest with no input applied before the first step
    ref = _gauss_seidel_loop(plant, ctrl, e, k_fb)
    _, y = control.forced_response(sys, T=np.arange(300) * 1e-3, U=e)
    assert_allclose(y, ref, rtol=1e-10, atol=1e-10)


# ------------------------------------------------------------------------ periodic (sampled) components
def _periodic_component(rng, name, n, m, p, period):
    """An N-periodic component: random matrices per phase of the step (a sampled component at Ts/N)."""
    phases = []
    for _ in range(period):
        A = rng.normal(size=(n, n))
        A *= 0.6 / max(abs(np.linalg.eigvals(A)))
        phases.append((A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), 0.3 * rng.normal(size=(p, m))))
    A, B, C, D = phases[0]
    return DiscreteComponent(name, A, B, C, D, tuple(f"u{i}" for i in range(m)),
                             tuple(f"y{i}" for i in range(p)), tuple(phases))


def _loop_by_steps(plant, ctrl, e, k_fb, algorithm):
    """Reference master loop with phase-dependent matrices (phase of the step from t_k: k mod N)."""
    dtype = np.result_type(e, float)
    xp, xc = np.zeros(plant.A.shape[0], dtype), np.zeros(ctrl.A.shape[0], dtype)
    yp = np.zeros(len(plant.outputs), dtype)
    yc = np.zeros(len(ctrl.outputs), dtype)
    rec = []
    for k in range(len(e)):
        rec.append(yp[0])
        Ap, Bp, Cp, Dp = plant.phase(k)
        Ac, Bc, Cc, Dc = ctrl.phase(k)
        if algorithm == "jacobi":
            up, uc = yc + np.array([e[k], 0.0]), k_fb * yp
            xp, xc = Ap @ xp + Bp @ up, Ac @ xc + Bc @ uc
            yp, yc = Cp @ xp + Dp @ up, Cc @ xc + Dc @ uc
        else:  # ctrl first (the sampled component), then plant; system input of t_{k+1} as the master
            uc = k_fb * yp
            xc = Ac @ xc + Bc @ uc
            yc = Cc @ xc + Dc @ uc
            up = yc + np.array([e[k + 1] if k + 1 < len(e) else 0.0, 0.0])
            xp = Ap @ xp + Bp @ up
            yp = Cp @ xp + Dp @ up
    return np.array(rec)


def _periodic_pair(seed, period):
    rng = np.random.default_rng(seed)
    plant = _random_component(rng, "plant", 4, 2, 2, feedthrough=True)
    ctrl = _periodic_component(rng, "ctrl", 3, 2, 2, period)
    k_fb = -0.05
    conns = [LinearConnection(("plant", f"y{i}"), ("ctrl", f"u{i}"), k_fb) for i in range(2)]
    conns += [LinearConnection(("ctrl", f"y{i}"), ("plant", f"u{i}")) for i in range(2)]
    kw = dict(system_inputs={"exc": [(("plant", "u0"), 1.0)]}, system_outputs={"out": (("plant", "y0"), 1.0)},
              step_size=1e-3)
    return plant, ctrl, conns, kw, k_fb


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_periodic_loop_matches_step_by_step_loop(algorithm):
    from orchestrator.linear_system import interconnect_gauss_seidel

    plant, ctrl, conns, kw, k_fb = _periodic_pair(5, 3)
    if algorithm == "jacobi":
        ps = interconnect_jacobi([plant, ctrl], conns, periodic=True, **kw)
    else:
        ps = interconnect_gauss_seidel([plant, ctrl], conns, order=["ctrl", "plant"], periodic=True, **kw)
    assert ps.period == 3
    e = np.random.default_rng(6).normal(size=200)
    e[0] = 0.0  # Gauss-Seidel reference: no input applied before the first step
    assert_allclose(ps.simulate(e[None, :])[0], _loop_by_steps(plant, ctrl, e, k_fb, algorithm),
                    rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_averaged_frf_is_the_fundamental_harmonic_of_the_record(algorithm):
    """Drive the step-by-step loop with e_k = exp(i w k h) until steady state; the record's fundamental
    (mean over one period of s_k exp(-i w k h)) is the averaged model's FRF; the aliases are not."""
    from orchestrator.linear_system import interconnect_gauss_seidel

    plant, ctrl, conns, kw, k_fb = _periodic_pair(7, 4)
    if algorithm == "jacobi":
        sys = interconnect_jacobi([plant, ctrl], conns, **kw)
    else:
        sys = interconnect_gauss_seidel([plant, ctrl], conns, order=["ctrl", "plant"], **kw)
    h, n = 1e-3, 600
    for f in (3.0, 47.0, 130.0, 333.0):
        k = np.arange(n)
        e = np.exp(2j * np.pi * f * k * h)
        s = _loop_by_steps(plant, ctrl, e, k_fb, algorithm)
        q = s[-4:] * np.exp(-2j * np.pi * f * k[-4:] * h)
        H = frequency_response(sys, np.array([f]))[0, 0, 0]
        assert abs(H - q.mean()) < 1e-9 * abs(H)
        assert np.std(q) > 1e-3 * abs(H)  # the record really is periodic-modulated (aliases exist)


def test_lifted_frf_equals_the_averaged_realization_for_a_sample_and_hold_component():
    """A controller-like component (samples into a 3-deep register on phase 0, holds on the others: the
    lifted map is defective) on an ill-scaled plant: the lifted evaluation behind frequency_response equals
    a direct solve of the N-fold averaged realization."""
    from orchestrator.linear_system import _frf_matrices, interconnect_gauss_seidel

    rng = np.random.default_rng(11)
    plant = _random_component(rng, "plant", 4, 2, 2, feedthrough=False)
    scale = np.diag([1e-6, 1e-3, 1.0, 1e3])  # states in very different units
    plant = DiscreteComponent("plant", np.linalg.solve(scale, plant.A @ scale), np.linalg.solve(scale, plant.B),
                              plant.C @ scale, plant.D, plant.inputs, plant.outputs)
    n = 2 + 3 * 2  # law state (2) + three commands of two channels
    A0, B0 = np.zeros((n, n)), np.zeros((n, 2))
    A0[:2, :2] = 0.5 * np.eye(2)
    B0[:2] = rng.normal(size=(2, 2))
    A0[2:4, :2] = rng.normal(size=(2, 2))
    B0[2:4] = rng.normal(size=(2, 2))
    A0[4:6, 2:4] = np.eye(2)
    A0[6:8, 4:6] = np.eye(2)
    C = np.zeros((2, n))
    C[:, 4:6] = 0.7 * np.eye(2)
    C[:, 2:4] = 0.3 * np.eye(2)
    hold = (np.eye(n), np.zeros((n, 2)), C, np.zeros((2, 2)))
    phases = ((A0, B0, C, np.zeros((2, 2))), hold, hold, hold)
    ctrl = DiscreteComponent("ctrl", A0, B0, C, np.zeros((2, 2)), ("u0", "u1"), ("y0", "y1"), phases)
    conns = [LinearConnection(("plant", f"y{i}"), ("ctrl", f"u{i}"), -0.05) for i in range(2)]
    conns += [LinearConnection(("ctrl", f"y{i}"), ("plant", f"u{i}")) for i in range(2)]
    sys = interconnect_gauss_seidel([plant, ctrl], conns, order=["ctrl", "plant"],
                                    system_inputs={"exc": [(("plant", "u0"), 1.0)]},
                                    system_outputs={"out": (("plant", "y0"), 1.0)}, step_size=1e-3)
    f = np.array([0.5, 20.0, 110.0, 240.0, 499.0])
    z = np.exp(2j * np.pi * f * 1e-3)
    A, B, Cs, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    direct = np.stack([Cs @ np.linalg.solve(zk * np.eye(A.shape[0]) - A, B) + D for zk in z])
    assert_allclose(frequency_response(sys, f), direct, rtol=1e-9)
    assert_allclose(_frf_matrices(A, B, Cs, D, z), direct, rtol=1e-9)
