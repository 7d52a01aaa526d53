"""The sampled-data reference against closed forms and a brute-force, exactly timed simulation.

Loop under test: a 1-DOF mass-spring-damper ``m x'' + c x' + k x = a + F`` (``a`` the held controller
command, ``F`` an external force), a discrete PD law ``c_k = -Kp x_k - Kd (x_k - x_{k-1}) / Ts + e_k``
sampled at ``t_k = k Ts`` (``e`` a digital excitation added at the sample), the command held from
``t_k + D``.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orchestrator.reference.sampled_data import (
    ContinuousPlant,
    DigitalController,
    SampledDataLoop,
    command_response,
    frequency_response,
    poles,
)

M, K, C = 1.0, (2 * np.pi * 20.0) ** 2, 2.0   # kg, N/m, N s/m
KP, KD = 3.0 * K, 200.0                         # N/m, N s/m
TS = 1e-3                                       # s


def _loop(delay, *, kp=KP, kd=KD, damping=C):
    """The loop as the reference's matrices; system inputs q = [e, F], output x."""
    A = np.array([[0.0, 1.0], [-K / M, -damping / M]])
    plant = ContinuousPlant(
        A=A, Ba=np.array([[0.0], [1.0 / M]]), Bq=np.array([[0.0, 0.0], [0.0, 1.0 / M]]),
        Cr=np.array([[1.0, 0.0], [0.0, 0.0]]), Drq=np.array([[0.0, 0.0], [1.0, 0.0]]),
        Cz=np.array([[1.0, 0.0]]), Dza=np.zeros((1, 1)), Dzq=np.zeros((1, 2)),
        commands=("a",), sampled=("x", "e"), inputs=("e", "F"), outputs=("x",))
    # r = [x_k, e_k]; xc = x_{k-1}
    ctrl = DigitalController(Ad=np.zeros((1, 1)), Bd=np.array([[1.0, 0.0]]), Cd=np.array([[kd / TS]]),
                             Dd=np.array([[-(kp + kd / TS), 1.0]]), Ts=TS, delay=delay)
    return SampledDataLoop(plant, ctrl)


def _zoh_pulse_tf(delta_frac):
    """Numerator and denominator (in z, descending) of the ZOH pulse transfer x/a of the undamped
    oscillator with the hold delayed by ``delta_frac * Ts`` (0 <= delta_frac < 1), by the modified
    z-transform of ``G(s)/s = (1/k) (1/s - s/(s^2 + w^2))`` (worked by hand, see the module docstring):
    ``G(z) = (1/k) z^-1 [1 - (z - 1)(z cos(phi) - cos(wT - phi)) / (z^2 - 2 cos(wT) z + 1)]``,
    ``phi = w (1 - delta_frac) T``."""
    w = np.sqrt(K / M)
    wT = w * TS
    phi = wT * (1 - delta_frac)
    den = np.array([1.0, -2 * np.cos(wT), 1.0])
    inner = np.polysub(den, np.polymul([1.0, -1.0], [np.cos(phi), -np.cos(wT - phi)]))
    return inner / K, np.polymul(den, [1.0, 0.0])


@pytest.mark.parametrize("n_delay, delta_frac", [(0, 0.0), (1, 0.0), (0, 0.5), (1, 0.37)])
def test_lifted_poles_equal_the_hand_derived_characteristic_polynomial(n_delay, delta_frac):
    """Undamped plant, P law: 1 + Kp z^-n G_delta(z) = 0. D = Ts (n = 1) must equal one sample z^-1."""
    num, den = _zoh_pulse_tf(delta_frac)
    den = np.polymul(den, [1.0] + [0.0] * n_delay)            # z^-n
    char = np.polyadd(den, KP * num)
    expected = np.roots(char)
    got = poles(_loop((n_delay + delta_frac) * TS, kd=0.0, damping=0.0))
    # The lifted state carries one extra history slot when delta > 0 and a PD state (here a pure
    # shift register, pole at 0 since Kd = 0): drop the exact zeros that the polynomial lacks.
    expected = expected[np.abs(expected) > 1e-9]
    got = got[np.abs(got) > 1e-9]
    assert len(got) == len(expected)
    for p in expected:
        assert np.min(np.abs(got - p)) < 1e-9 * max(1.0, abs(p))


def test_one_sample_delay_is_z_inverse_in_the_pd_loop():
    """With the PD law, D = Ts gives z (z^2 - 2cz + 1) z + (1-c)/k (z+1)((Kp + Kd/Ts) z - Kd/Ts) = 0."""
    w = np.sqrt(K / M)
    c = np.cos(w * TS)
    osc = [1.0, -2 * c, 1.0]
    law = np.polymul([1.0, 1.0], [(KP + KD / TS) * (1 - c) / K, -KD / TS * (1 - c) / K])
    for n_delay in (0, 1):
        char = np.polyadd(np.polymul(osc, [1.0, 0.0] + [0.0] * n_delay), law)
        expected = np.roots(char)
        got = poles(_loop(n_delay * TS, damping=0.0))
        got = got[np.abs(got) > 1e-9]
        assert len(got) == len(expected)
        for p in expected:
            assert np.min(np.abs(got - p)) < 1e-9


def test_open_loop_frf_is_plant_times_hold_and_delay():
    """No feedback (Kp = Kd = 0): e -> x is P(jw) (1 - e^{-jwT})/(jwT) e^{-jwD}; F -> x is P(jw)."""
    f = np.array([3.0, 20.0, 77.0, 310.0, 499.0])
    w = 2 * np.pi * f
    P = 1.0 / (M * (1j * w) ** 2 + C * 1j * w + K)
    for D in (0.0, 0.3 * TS, 1.0 * TS, 2.7 * TS):
        H = frequency_response(_loop(D, kp=0.0, kd=0.0), f)
        hold = (1 - np.exp(-1j * w * TS)) / (1j * w * TS) * np.exp(-1j * w * D)
        np.testing.assert_allclose(H[:, 0, 0], P * hold, rtol=1e-10)
        np.testing.assert_allclose(H[:, 0, 1], P, rtol=1e-10)


def test_pure_delay_in_the_digital_command_path():
    """Sensitivity with no plant dynamics reaching the sensor: c = e exactly, at every frequency."""
    loop = _loop(0.4 * TS, kp=0.0, kd=0.0)
    S = command_response(loop, [1.0, 100.0, 499.0])
    np.testing.assert_allclose(S[:, 0, 0], 1.0, atol=1e-12)


def _brute_force(delay, f_hz, input_name, *, settle=0.3, window=1.0):
    """Fundamental of x(t) for a cosine input, by solve_ivp (DOP853, rtol 1e-12) between the events of an
    exactly timed PD controller in plain Python: samples at t_k, command switched at t_k + D.

    The window holds a whole number of excitation periods and of sample periods, so every alias
    (``f + i / Ts``) integrates to zero and the projection is the fundamental exactly (to the solver)."""
    w = 2 * np.pi * f_hz
    n_total = int(round((settle + window) / TS))
    exc = (lambda t: np.cos(w * t)) if input_name == "e" else (lambda t: 0.0)
    force = (lambda t: np.cos(w * t)) if input_name == "F" else (lambda t: 0.0)

    def rhs(t, s, a):
        x, v = s[0], s[1]
        acc = (a + force(t) - C * v - K * x) / M
        on = 1.0 if t >= settle else 0.0
        return [v, acc, on * x * np.cos(w * t), -on * x * np.sin(w * t)]

    # Events: sample instants and command switch instants, merged.
    state = np.zeros(4)
    x_prev = 0.0
    pending = []          # (time it takes effect, command)
    a_now = 0.0
    t = 0.0
    samples = [k * TS for k in range(n_total)]
    events = sorted({*(k * TS for k in range(n_total)), *(k * TS + delay for k in range(n_total)),
                     settle, settle + window})
    events = [e for e in events if e <= settle + window + 1e-15]
    next_sample = 0
    for t_next in events:
        if t_next > t:
            sol = solve_ivp(rhs, (t, t_next), state, method="DOP853", rtol=1e-12, atol=1e-14, args=(a_now,))
            state = sol.y[:, -1]
            t = t_next
        # sample(s) due at t
        while next_sample < n_total and abs(samples[next_sample] - t) < 1e-12:
            x_k = state[0]
            c_k = -KP * x_k - KD * (x_k - x_prev) / TS + exc(t)
            x_prev = x_k
            pending.append((t + delay, c_k))
            next_sample += 1
        while pending and pending[0][0] <= t + 1e-12:
            a_now = pending.pop(0)[1]
    return 2.0 / window * (state[2] + 1j * state[3])


@pytest.mark.slow
@pytest.mark.parametrize("delay_frac", [0.0, 0.37, 1.37])
def test_fundamental_harmonic_equals_exactly_timed_simulation(delay_frac):
    """FRF e -> x and F -> x against solve_ivp with the event-driven controller: < 1e-4 relative."""
    delay = delay_frac * TS
    f = 37.0
    H = frequency_response(_loop(delay), [f])[0, 0]
    for j, name in enumerate(("e", "F")):
        sim = _brute_force(delay, f, name)
        assert abs(sim - H[j]) / abs(H[j]) < 1e-4, (name, sim, H[j])
