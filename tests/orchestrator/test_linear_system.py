"""The analytic Jacobi loop model equals a step-by-step Jacobi loop over the same components."""

import control
import numpy as np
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
