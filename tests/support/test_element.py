"""Time-domain viscoelastic element vs closed forms, the complex stiffness and its own state space."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad
from scipy.linalg import expm

from fmus.support.element import (
    ViscoelasticElement,
    ViscoelasticSupport,
    complex_stiffness,
    element_state_space,
    hermite_weights,
)
from fmus.support.material import MasterCurveRangeWarning, Material
from fmus.support.prony import PronySeries
from fmus.support.ring import RingGeometry
from fmus.support.temperature import WLFShift

T_REF = 298.15
E0, EN, TN = 1.0e6, np.array([2.0e6, 1.5e6, 1.0e6, 0.5e6]), np.array([1e-4, 1e-3, 1e-2, 1e-1])
KINDS = ("radial", "radial", "tilt", "tilt")


@pytest.fixture
def support():
    mat = Material(
        "test",
        PronySeries.from_values(E0, EN, TN),
        WLFShift(8.61, 200.4, T_REF),
        205.0,
        temperature_range=(273.15, 333.15),
    )
    return ViscoelasticSupport(mat, RingGeometry.from_values(0.036, 0.023, 0.010))


def _by_hand_at(temperature):
    """a_T (WLF) and k_T = T/T_ref written out, independent of the code under test."""
    a_t = 10 ** (-8.61 * (temperature - T_REF) / (200.4 + temperature - T_REF))
    return a_t, temperature / T_REF


@pytest.mark.parametrize("temperature", [T_REF, 313.15, 278.15])
def test_step_strain_relaxes_as_e0_plus_sum_en_exp(support, temperature):
    a_t, k_t = _by_hand_at(temperature)
    el = ViscoelasticElement(support, temperature=temperature)
    u0, zero = np.array([1e-4, -2e-4, 1e-3, 5e-4]), np.zeros(4)
    rng = np.random.default_rng(0)
    steps = rng.uniform(2e-5, 3e-4, 1500)  # uneven steps: the update is exact for any h
    t = np.concatenate([[0.0], np.cumsum(steps)])
    f = [el.forces(u0)]
    for h in steps:
        el.advance(u0, zero, u0, zero, h)
        f.append(el.forces(u0))
    relax = k_t * (E0 + np.exp(-t[:, None] / (a_t * TN)) @ EN)  # E(t) at this temperature [Pa]
    expected = -relax[:, None] * support.factors * u0
    assert_allclose(np.array(f), expected, rtol=1e-11)


def test_constant_velocity_with_tiny_steps_has_no_cancellation(support):
    # h/tau down to 1e-8: the weights ~ h^(j+1)/tau must come from the series, not the cancelling closed form
    el = ViscoelasticElement(support, temperature=T_REF)
    v, h, n = np.full(4, 1e-3), 1e-8, 400
    for k in range(n):
        el.advance(v * k * h, v, v * (k + 1) * h, v, h)
    t = np.longdouble(n * h)
    tau = TN.astype(np.longdouble)
    q_exact = 1e-3 * (t - tau * (-np.expm1(-t / tau)))  # response to u = v t from rest
    assert_allclose(el.q[0], q_exact.astype(float), rtol=1e-9)


def test_hermite_weights_are_the_incomplete_gamma_integrals_on_both_branches():
    tau = np.array([3e-3, 1e-3, 5e-4, 1e-4])  # h/tau = 0.33, 1, 2, 10 with h = 1e-3 (both branches)
    w = hermite_weights(1e-3, tau)
    for j in range(4):
        ref = [
            quad(lambda s, t=t, j=j: np.exp(-s / t) * s**j / t, 0, 1e-3, epsabs=0, epsrel=1e-13)[0]
            for t in tau
        ]
        assert_allclose(w[j], ref, rtol=1e-11)


@pytest.mark.parametrize("temperature", [T_REF, 313.15])
@pytest.mark.parametrize("frequency", [5.0, 50.0, 400.0])
def test_harmonic_steady_state_equals_complex_stiffness(support, temperature, frequency):
    """Sinusoidal relative motion from rest; after the transients (12 tau_max) fit F = a sin + b cos.

    100 steps per period; the requirement is 0.5 %, the cubic Hermite update gives ~3e-8."""
    w = 2 * np.pi * frequency
    h = 1.0 / (frequency * 100)
    n_total = int(np.ceil(1.2 / h / 100)) * 100 + 400
    amp = np.array([1e-4, 2e-4, 1e-3, 2e-3])
    el = ViscoelasticElement(support, temperature=temperature)
    t = np.arange(n_total + 1) * h
    u, v = amp * np.sin(w * t[:, None]), amp * w * np.cos(w * t[:, None])
    f = np.empty((n_total + 1, 4))
    for k in range(n_total + 1):
        f[k] = el.forces(u[k])
        if k < n_total:
            el.advance(u[k], v[k], u[k + 1], v[k + 1], h)
    last = slice(n_total - 400, n_total)  # 4 periods
    basis = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last])])
    coef, *_ = np.linalg.lstsq(basis, f[last], rcond=None)
    k_td = -(coef[0] + 1j * coef[1]) / amp  # F = -Im(k* X e^{iwt})
    k_ref = np.array([complex_stiffness(support, w, temperature, direction=d) for d in KINDS])
    assert np.all(np.abs(k_td - k_ref) / np.abs(k_ref) < 5e-3)  # the required 0.5 %
    assert_allclose(k_td, k_ref, rtol=1e-6)  # what the scheme delivers (measured 3e-8)
    assert_allclose(k_td.imag, k_ref.imag, rtol=1e-6)  # damping part on its own


def test_state_space_transfer_function_is_minus_complex_stiffness(support):
    a, b, c, d = element_state_space(support, 313.15)
    assert a.shape == (16, 16) and b.shape == (16, 4) and c.shape == (4, 16) and d.shape == (4, 4)
    for w in (0.0, 3.0, 300.0, 3e4):
        g = c @ np.linalg.solve(1j * w * np.eye(16) - a, b) + d
        ref = np.diag([complex_stiffness(support, w, 313.15, direction=k) for k in KINDS])
        assert_allclose(g, -ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


def test_element_steps_equal_the_exact_cubic_propagation_of_its_state_space(support):
    """Augment the state space with u and its 3 derivatives, propagate with expm: exact for cubic inputs."""
    a, b, c, d = element_state_space(support, T_REF)
    n, m, h = a.shape[0], 4, 2e-4
    big = np.zeros((n + 4 * m, n + 4 * m))
    big[:n, :n], big[:n, n : n + m] = a, b
    for i in range(3):  # chain of integrators u -> du -> d2u -> d3u
        big[n + i * m : n + (i + 1) * m, n + (i + 1) * m : n + (i + 2) * m] = np.eye(m)
    phi = expm(big * h)
    rng = np.random.default_rng(42)
    u_k = np.cumsum(rng.normal(0, 1e-5, (40, 4)), axis=0)
    v_k = rng.normal(0, 0.1, (40, 4))
    el = ViscoelasticElement(support, temperature=T_REF)
    x = np.zeros(n)
    for k in range(39):
        u0, v0, u1, v1 = u_k[k], v_k[k], u_k[k + 1], v_k[k + 1]
        # forward Hermite coefficients, written independently of the code under test
        c2 = (3 * (u1 - u0) / h - 2 * v0 - v1) / h
        c3 = (2 * (u0 - u1) / h + v0 + v1) / h**2
        assert_allclose(el.forces(u0), c @ x + d @ u0, rtol=1e-9, atol=1e-9)
        x = (phi @ np.concatenate([x, u0, v0, 2 * c2, 6 * c3]))[:n]
        el.advance(u0, v0, u1, v1, h)
        assert_allclose(el.q.ravel(), x, rtol=1e-8, atol=1e-14)


def test_relax_sets_the_static_stiffness(support):
    el = ViscoelasticElement(support, temperature=T_REF)
    u = np.array([1e-4, 0, 0, 1e-3])
    el.relax(u)
    assert_allclose(el.forces(u), -support.factors * E0 * u, rtol=1e-13)


def test_temperature_outside_range_warns_once_per_excursion(support):
    el = ViscoelasticElement(support, temperature=T_REF)
    with pytest.warns(MasterCurveRangeWarning, match=r"15\.0 K above"):
        el.set_temperature(333.15 + 15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        el.set_temperature(333.15 + 16)  # still outside: no new warning per step
        el.set_temperature(300.0)
    with pytest.warns(MasterCurveRangeWarning, match=r"3\.0 K below"):
        el.set_temperature(270.15)
