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
    record_response,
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


def _brute_force(delay, f_hz, input_name, *, settle=0.3, window=1.0, hold=0.0, record=None):
    """Fundamental of x(t) for a cosine input, by solve_ivp (DOP853, rtol 1e-12) between the events of an
    exactly timed PD controller in plain Python: samples at t_k, command switched at t_k + D.

    ``hold > 0``: the force is the cosine's value at the last multiple of ``hold`` (as a master holds a
    system input over its step), switched by events at those instants; ``record`` (a list) then receives
    the fundamental of the sequence ``x(n hold)`` over the window as well (what a record at the
    communication points shows).

    The window holds a whole number of excitation periods and of sample periods, so every alias
    (``f + i / Ts``) integrates to zero and the projection is the fundamental exactly (to the solver)."""
    w = 2 * np.pi * f_hz
    n_total = int(round((settle + window) / TS))
    exc = (lambda t: np.cos(w * t)) if input_name == "e" else (lambda t: 0.0)
    if input_name != "F":
        force = lambda t, held: 0.0  # noqa: E731
    elif hold > 0:
        force = lambda t, held: held  # noqa: E731
    else:
        force = lambda t, held: np.cos(w * t)  # noqa: E731
    n_hold = int(round((settle + window) / hold)) if hold > 0 else 0

    def rhs(t, s, a, held):
        x, v = s[0], s[1]
        acc = (a + force(t, held) - C * v - K * x) / M
        on = 1.0 if t >= settle else 0.0
        return [v, acc, on * x * np.cos(w * t), -on * x * np.sin(w * t)]

    # Events: sample instants and command switch instants, merged.
    state = np.zeros(4)
    x_prev = 0.0
    pending = []          # (time it takes effect, command)
    a_now = 0.0
    t = 0.0
    samples = [k * TS for k in range(n_total)]
    holds = [n * hold for n in range(n_hold)]
    events = sorted({*(k * TS for k in range(n_total)), *(k * TS + delay for k in range(n_total)),
                     *holds, settle, settle + window})
    events = [e for e in events if e <= settle + window + 1e-15]
    next_sample = 0
    held = 1.0  # cos(0): the value held over the first step
    samples_x = {}  # n -> x(n hold) e^{-j w n hold} (near-equal event times counted once)
    for t_next in events:
        if t_next > t:
            sol = solve_ivp(rhs, (t, t_next), state, method="DOP853", rtol=1e-12, atol=1e-14,
                            args=(a_now, held))
            state = sol.y[:, -1]
            t = t_next
        if hold > 0:
            n_now = np.floor(t / hold + 1e-9)
            held = np.cos(w * hold * n_now)
            if abs(t - n_now * hold) < 1e-12 and settle - 1e-12 <= t < settle + window - 1e-12:
                samples_x.setdefault(int(n_now), state[0] * np.exp(-1j * w * n_now * hold))
        # sample(s) due at t
        while next_sample < n_total and abs(samples[next_sample] - t) < 1e-12:
            x_k = state[0]
            c_k = -KP * x_k - KD * (x_k - x_prev) / TS + exc(t)
            x_prev = x_k
            pending.append((t + delay, c_k))
            next_sample += 1
        while pending and pending[0][0] <= t + 1e-12:
            a_now = pending.pop(0)[1]
    if record is not None:
        assert len(samples_x) == int(round(window / hold))
        record.append(2.0 * np.mean(list(samples_x.values())))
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


@pytest.mark.slow
@pytest.mark.parametrize("delay_frac", [0.37, 1.25])
def test_fundamental_harmonic_of_a_held_force_equals_exactly_timed_simulation(delay_frac):
    """F held over h = Ts/2 (a master's macro step), PD loop with 0.37 Ts of delay (1.25 Ts: the command
    switches in the middle of a step), at 410 Hz (near the controller's Nyquist frequency, where the held
    input's aliases f - 1/h fold onto f at the sampler): F -> x against solve_ivp with the held force
    switched at every multiple of h and the event-driven controller: < 1e-5 relative (the solver agrees to
    5e-7). Replacing the exact held input in the lifted term by its fundamental alone (``H_h`` times the
    continuous term) would be 6e-4 off here; the continuous-input FRF is 0.66 off.
    The sequence x(n h) (a record at the communication points) against ``record_response``: < 1e-8 (it
    differs from the continuous fundamental by 1.3 %, the aliases folded by that sampling)."""
    delay, f, h = delay_frac * TS, 410.0, TS / 2
    H_held = frequency_response(_loop(delay).held(h), [f])[0, 0, 1]
    H_cont = frequency_response(_loop(delay), [f])[0, 0, 1]
    R = record_response(_loop(delay).held(h), [f])[0, 0, 1]
    rec = []
    sim = _brute_force(delay, f, "F", hold=h, record=rec)
    assert abs(sim - H_held) / abs(H_held) < 1e-5, (sim, H_held)
    assert abs(H_cont - H_held) / abs(H_held) > 1e-1
    assert abs(rec[0] - R) / abs(R) < 1e-8, (rec[0], R)
    assert abs(R - H_held) / abs(H_held) > 1e-2


def _first_order_held_fundamental(a, b, f, h):
    """Fundamental of x for ``x' = -a x + b q_h``, ``q_h = e^{j w n h}`` on ``[n h, (n+1) h)``, derived in
    the time domain step by step (not from a transfer function): in steady state
    ``x(n h + s) = e^{j w n h} [X e^{-a s} + (b/a)(1 - e^{-a s})]`` with ``X e^{j w h} = X e^{-a h} +
    (b/a)(1 - e^{-a h})``; the fundamental is the mean over one step of ``x(n h + s) e^{-j w (n h + s)}``,
    integrated here in closed form."""
    w = 2 * np.pi * f
    X = (b / a) * (1 - np.exp(-a * h)) / (np.exp(1j * w * h) - np.exp(-a * h))

    def mean_exp(p):  # (1/h) int_0^h e^{-p s} ds
        return (1 - np.exp(-p * h)) / (p * h)

    return X * mean_exp(a + 1j * w) + (b / a) * (mean_exp(1j * w) - mean_exp(a + 1j * w))


@pytest.mark.parametrize("h", [1e-4, 5e-4, 2e-3])
def test_held_input_of_a_first_order_plant_without_controller(h):
    """No controller: the reference's FRF of a held input equals the step-by-step time-domain closed form,
    ``= b / (jw + a) (1 - e^{-jwh}) / (jwh)``; the poles do not change; h -> 0 is the continuous input."""
    a, b = 2 * np.pi * 30.0, 3.0
    plant = ContinuousPlant(A=np.array([[-a]]), Ba=np.zeros((1, 0)), Bq=np.array([[b]]), Cr=np.zeros((0, 1)),
                            Drq=np.zeros((0, 1)), Cz=np.array([[1.0]]), Dza=np.zeros((1, 0)),
                            Dzq=np.zeros((1, 1)), inputs=("q",), outputs=("x",))
    loop = SampledDataLoop(plant)
    f = np.array([1.0, 30.0, 170.0, 480.0, 0.9 / h])
    got = frequency_response(loop.held(h), f)[:, 0, 0]
    np.testing.assert_allclose(got, _first_order_held_fundamental(a, b, f, h), rtol=1e-10)
    w = 2 * np.pi * f
    np.testing.assert_allclose(got, b / (1j * w + a) * (1 - np.exp(-1j * w * h)) / (1j * w * h), rtol=1e-10)
    np.testing.assert_allclose(poles(loop.held(h)), poles(loop))
    cont = frequency_response(loop, f)[:, 0, 0]
    np.testing.assert_allclose(frequency_response(loop.held(h * 1e-6), f)[:, 0, 0], cont, rtol=1e-5)
    # The record x(n h) of that steady state is X e^{j w n h}: its fundamental is X itself.
    w = 2 * np.pi * f
    X = (b / a) * (1 - np.exp(-a * h)) / (np.exp(1j * w * h) - np.exp(-a * h))
    np.testing.assert_allclose(record_response(loop.held(h), f)[:, 0, 0], X, rtol=1e-10)
    # Gauss-Seidel's hold of the step's END value, q_h = e^{j w (n+1) h} on [n h, (n+1) h): the same
    # derivation with the input phasor e^{j w h}: every result times e^{j w h}.
    end = loop.held(h, "end")
    np.testing.assert_allclose(frequency_response(end, f)[:, 0, 0],
                               _first_order_held_fundamental(a, b, f, h) * np.exp(1j * w * h), rtol=1e-10)
    np.testing.assert_allclose(record_response(end, f)[:, 0, 0], X * np.exp(1j * w * h), rtol=1e-10)


def test_held_input_open_loop_and_digital_input():
    """Open loop (Kp = Kd = 0) with F held over h = Ts/5: F -> x is P(jw) (1 - e^{-jwh})/(jwh). The
    digital excitation e (sampled at t_k, a step start) is the same held or not, with the loop closed."""
    f = np.array([3.0, 20.0, 77.0, 310.0, 499.0])
    w = 2 * np.pi * f
    h = TS / 5
    P = 1.0 / (M * (1j * w) ** 2 + C * 1j * w + K)
    H = frequency_response(_loop(0.3 * TS, kp=0.0, kd=0.0).held(h), f)
    np.testing.assert_allclose(H[:, 0, 1], P * (1 - np.exp(-1j * w * h)) / (1j * w * h), rtol=1e-10)
    closed = _loop(0.3 * TS)
    np.testing.assert_allclose(frequency_response(closed.held(h), f)[:, 0, 0],
                               frequency_response(closed, f)[:, 0, 0], rtol=1e-12)
    # Held at the step's end (Gauss-Seidel), the sampler reads e(t_k + h): one step of lead, e^{jwh}.
    np.testing.assert_allclose(frequency_response(closed.held(h, "end"), f)[:, 0, 0],
                               frequency_response(closed, f)[:, 0, 0] * np.exp(1j * w * h), rtol=1e-12)
    np.testing.assert_allclose(command_response(closed.held(h, "end"), f)[:, 0, 0],
                               command_response(closed, f)[:, 0, 0] * np.exp(1j * w * h), rtol=1e-12)


def test_held_closed_loop_converges_to_the_continuous_input_at_first_order():
    """Closed PD loop, F -> x: the held FRF tends to the continuous one as h = Ts/N shrinks, error ~ w h / 2
    (the hold's half-step lag): halves from N = 8 to 16 to 32."""
    f = np.array([37.0, 150.0, 400.0])
    loop = _loop(0.37 * TS)
    cont = frequency_response(loop, f)[:, 0, 1]
    err = [np.max(np.abs(frequency_response(loop.held(TS / n), f)[:, 0, 1] / cont - 1)) for n in (8, 16, 32)]
    ratios = np.array(err[:-1]) / np.array(err[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.2)), err


def test_hold_that_does_not_divide_the_period_is_refused():
    with pytest.raises(ValueError, match="does not divide the controller period"):
        _loop(0.0).held(TS / 2.5)
    with pytest.raises(ValueError, match="needs the communication step"):
        record_response(_loop(0.0), [10.0])


@pytest.mark.parametrize("delay_frac", [0.0, 0.37, 1.0, 1.25])
def test_record_at_the_sample_instants_is_the_lifted_solution(delay_frac):
    """With h = Ts/4 the record's samples at t_k are x(t_k) of the lifted solution; a record with h = Ts
    (N = 1) is exactly that sequence, so its fundamental is the lifted phasor of x. And as h shrinks the
    record tends to the continuous fundamental (aliases at multiples of 1/h vanish)."""
    loop = _loop(delay_frac * TS)
    f = np.array([37.0, 150.0, 400.0])
    from orchestrator.reference.sampled_data import _lifted_phasors, lift

    lifted = lift(loop.held(TS))
    x_k = np.array([_lifted_phasors(loop.held(TS), lifted, 2 * np.pi * fk)[0][0] for fk in f])
    np.testing.assert_allclose(record_response(loop.held(TS), f)[:, 0, :], x_k, rtol=1e-10)
    cont = frequency_response(loop.held(TS / 64), f)[:, 0, :]
    np.testing.assert_allclose(record_response(loop.held(TS / 64), f)[:, 0, :], cont, rtol=2e-3)
