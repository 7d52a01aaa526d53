"""Exact sampled-data model of a continuous plant under a digital controller: the physically timed loop.

This is the *reference* the co-simulation is checked against (``rotorcosim check-coupling``). It knows
nothing of communication steps or coupling schemes: the plant is continuous, the controller samples at
``t_k = t0 + k Ts`` and its command reaches the plant through a zero-order hold after a delay ``D``.

Model
-----
Continuous plant (state ``x`` (n,), analog commands ``a`` (n_a,), continuous system inputs ``q`` (n_q,))::

    x' = A x + Ba a + Bq q
    r  = Cr x + Drq q             sampled inputs (what the ADC reads, and digital system inputs)
    z  = Cz x + Dza a + Dzq q     system outputs (continuous)

``r`` must not depend on ``a`` directly (a sample taken at the instant the hold jumps is undefined).

Digital controller at period ``Ts`` (state ``xc`` (m,), commands ``c_k`` (n_a,))::

    c_k      = Cd xc_k + Dd r(t_k)
    xc_{k+1} = Ad xc_k + Bd r(t_k)

Hold and delay: the analog command is ``a(s) = c_k`` for ``s`` in ``[t_k + D, t_{k+1} + D)``, ``a = 0``
before ``t_0 + D``. With ``D = n Ts + delta`` (integer ``n >= 0``, ``0 <= delta < Ts``) the interval
``[t_k, t_{k+1})`` sees ``c_{k-n-1}`` for its first ``delta`` seconds and ``c_{k-n}`` for the rest.

Lifted model (exact for any ``D >= 0``: the delay splits the hold interval, as in the modified z-transform).
State ``S_k = [x(t_k), xc_k, c_{k-1}, ..., c_{k-L}]`` with ``L = n + 1`` if ``delta > 0`` else ``n``::

    x(t_{k+1}) = Phi x(t_k) + Gamma1 c_{k-n-1} + Gamma0 c_{k-n} + (input term)
    Phi = e^{A Ts},  Gamma0 = int_0^{Ts-delta} e^{A s} ds Ba,  Gamma1 = e^{A (Ts-delta)} int_0^delta e^{A s} ds Ba

The closed-loop poles are the eigenvalues ``z`` of the lifted matrix (continuous equivalents
``s = ln(z) / Ts``).

Frequency response (what :func:`frequency_response` returns): for a system input ``q(t) = Q e^{j w t}``,
the *fundamental harmonic* (the component at ``w``) of the continuous output ``z(t)`` in steady state.

Held system inputs. A co-simulation master defines a system input at its communication points only: it sets
``q(t_n)`` at ``t_n = n h`` and the components see that value over the whole step ``[t_n, t_n + h)``.
The input the plant receives is therefore the zero-order hold ``q_h(t) = q(t_n)`` on the ``h`` grid, and
the reference models exactly that (``SampledDataLoop.input_hold = h``; ``h = 0`` is the continuous input
``q_h = q``). With a controller, ``h = Ts / N`` (integer ``N >= 1``, so every sample instant ``t_k`` is a
communication point). For ``q = Q e^{j w t}``::

    q_h(t) = Q e^{j w t} g(t),    g(t) = e^{-j w (t - t_n)} on [t_n, t_n + h)   (g periodic, period h)

so ``q_h`` has the component ``Q H_h(w)`` at ``w``, ``H_h(w) = mean(g) = (1 - e^{-j w h}) / (j w h)``,
and aliases at ``w + 2 pi m / h`` (``m != 0``). Three consequences:

* the sampled path is unchanged: the ADC reads ``q_h(t_k) = q(t_k)`` (``t_k`` is a step start);
* the continuous path gets the hold factor: ``Bq`` and ``Dzq`` act on ``Q H_h(w)`` in the output's
  fundamental (the aliases of ``q_h`` leave the LTI plant at their own frequencies, not at ``w``);
* the sampled feedback sees the *whole* held input, aliases included (they fold onto ``w`` at the
  sampler), so the lifted input term integrates ``q_h`` exactly rather than using ``H_h``::

    Gamma_q(w) = sum_{i=0}^{N-1} e^{j w i h} e^{A (N-1-i) h} Gamma_h,    Gamma_h = int_0^h e^{A s} ds Bq

  (``x(t_{k+1})`` gets ``Gamma_q(w) Q e^{j w t_k}``; ``Gamma_q -> e^{j w Ts} int_0^Ts e^{(A - j w I) u} du
  Bq``, the continuous input's term, as ``h -> 0``).

A system input that reaches only ``r`` (a *digital* input, e.g. the controller's excitation, added to the
command at the sample) is thus the same held or not.

Which value is held is the master's definition of a system input and depends on the coupling scheme:
Jacobi hands the components ``q(t_n)`` for the step ``[t_n, t_{n+1})``; Gauss-Seidel sets the system
inputs of ``t_{n+1}`` before any component steps (like the output of an upstream component) and hands
``q(t_{n+1})``. In general the plant sees ``q_h(t) = q(t_n + tau)`` on ``[t_n, t_n + h)``
(``SampledDataLoop.input_advance = tau``: 0 or ``h``) and the ADC at ``t_k`` reads ``q(t_k + tau)``; since
``q(t + tau) = Q e^{j w tau} e^{j w t}``, every path (the digital one too) gets the factor
``e^{j w tau}``. For Gauss-Seidel the continuous path's factor is thus ``e^{j w h} H_h(w) =
(e^{j w h} - 1) / (j w h)``: the hold of the step's *end* value leads by ``w h / 2``.

With ``S_k = S e^{j w t_k}``, ``c_k = C e^{j w t_k}`` and ``z = e^{j w Ts}``::

    (z I - A_lift) S = B_lift(w) Q,         C = K_lift S + Dd Drq Q

(``B_lift(w)`` is the frequency-independent digital part plus ``Gamma_q(w)`` in the plant rows).
The held, delayed command ``a(t)`` has at ``w`` the component (the ZOH and delay factor)::

    a_w = C (1 - e^{-j w Ts}) / (j w Ts) e^{-j w D}

(the other harmonics, at ``w + 2 pi i / Ts``, are aliases and excluded by definition), and the plant, being
LTI, answers at ``w`` with ``X = (j w I - A)^-1 (Ba a_w + Bq H_h Q)``, ``Z = Cz X + Dza a_w + Dzq H_h Q``.
A digital system input thus gets the sampled-data formula ``P(jw) ZOH(jw) e^{-jwD} (sampled loop)``; a
continuous input (an external force) gets its held continuous path ``Cz (jwI - A)^-1 Bq H_h(w)`` plus the
sampled feedback it causes (all of it times ``e^{j w tau}``).

Outputs at the communication points (:func:`record_response`): a co-simulation records ``z(t_n)`` only, so
the like-for-like reference is the fundamental of the sampled sequence ``z(t_n)``, which adds to ``Z`` the
aliases ``w + 2 pi m / h`` folded onto ``w`` by that sampling; it is computed exactly by stepping the plant
across one controller period from the lifted state (the function's docstring). For a plant without a
controller it is the ZOH-equivalent ``Cz (e^{jwh} I - e^{Ah})^-1 Gamma_h + Dzq``.

The digital command response ``C / Q`` (:func:`command_response`, at the sample instants) gives the input
sensitivity of an injection point: the transfer from an excitation added to the command to that command.

Without a controller (``m = n_a = 0``) the loop is the continuous plant: poles ``eig(A)``, FRF
``(Cz (jwI - A)^-1 Bq + Dzq) H_h(w)`` (any ``h >= 0``). Holding an input changes no pole.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class ContinuousPlant:
    """The continuous part of the loop (module docstring for the equations).

    Attributes
    ----------
    A : (n, n) ndarray
    Ba : (n, n_a) ndarray
        Analog command inputs (the held, delayed controller commands).
    Bq : (n, n_q) ndarray
        Continuous system inputs.
    Cr, Drq : (n_r, n), (n_r, n_q) ndarray
        Sampled inputs of the controller.
    Cz, Dza, Dzq : (n_z, n), (n_z, n_a), (n_z, n_q) ndarray
        System outputs.
    commands, sampled, inputs, outputs : tuple of str
        Names of ``a``, ``r``, ``q``, ``z``.
    """

    A: np.ndarray
    Ba: np.ndarray
    Bq: np.ndarray
    Cr: np.ndarray
    Drq: np.ndarray
    Cz: np.ndarray
    Dza: np.ndarray
    Dzq: np.ndarray
    commands: tuple[str, ...] = ()
    sampled: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()


@dataclass(frozen=True)
class DigitalController:
    """``c_k = Cd xc_k + Dd r_k``, ``xc_{k+1} = Ad xc_k + Bd r_k`` at period ``Ts`` [s], delay ``D`` [s].

    ``Ad`` (m, m), ``Bd`` (m, n_r), ``Cd`` (n_a, m), ``Dd`` (n_a, n_r).
    """

    Ad: np.ndarray
    Bd: np.ndarray
    Cd: np.ndarray
    Dd: np.ndarray
    Ts: float
    delay: float = 0.0


@dataclass(frozen=True)
class SampledDataLoop:
    """A continuous plant closed by one digital controller (or none: ``controller=None``).

    ``input_hold`` [s] is the step ``h`` over which the system inputs are held (the master's macro step:
    module docstring); 0 means continuous inputs. With a controller it must be ``Ts / N``, integer ``N``.
    ``input_advance`` [s] is ``tau`` of the held value ``q(t_n + tau)`` (0: the step's start, Jacobi; ``h``:
    its end, Gauss-Seidel).
    """

    plant: ContinuousPlant
    controller: DigitalController | None = None
    metadata: dict = field(default_factory=dict)
    input_hold: float = 0.0
    input_advance: float = 0.0

    def __post_init__(self):
        h, tau = self.input_hold, self.input_advance
        if not (np.isfinite(h) and h >= 0):
            raise ValueError(f"input_hold must be a finite number >= 0 s, got {h!r}")
        if not np.isfinite(tau):
            raise ValueError(f"input_advance must be a finite number [s], got {tau!r}")
        if h > 0 and self.controller is not None:
            _hold_divisor(h, self.controller.Ts)

    @property
    def sample_period(self) -> float | None:
        return None if self.controller is None else self.controller.Ts

    def held(self, h: float, value_at: str = "start") -> SampledDataLoop:
        """The same loop with its system inputs held over steps of ``h`` [s] (``0``: continuous), at the
        value of the step's ``"start"`` (``q(t_n)``, Jacobi) or ``"end"`` (``q(t_{n+1})``, Gauss-Seidel)."""
        if value_at not in ("start", "end"):
            raise ValueError(f"value_at must be 'start' or 'end', got {value_at!r}")
        h = float(h)
        return replace(self, input_hold=h, input_advance=h if value_at == "end" else 0.0)


def _hold_divisor(h: float, Ts: float) -> int:
    """``N = Ts / h``, refused unless an integer >= 1 (to 1e-9)."""
    n = Ts / h
    if round(n) < 1 or abs(n - round(n)) > 1e-9 * max(n, 1.0):
        raise ValueError(f"input hold {h:g} s does not divide the controller period {Ts:g} s; "
                         "use h = Ts / N with an integer N")
    return int(round(n))


def _zoh(A: np.ndarray, B: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{A tau}, int_0^tau e^{A s} ds B)`` from one exponential of ``[[A, B], [0, 0]] tau`` (Van Loan:
    exact also for singular ``A``, the free rotor's rigid-body modes)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m), dtype=np.result_type(A, B))
    M[:n, :n], M[:n, n:] = A * tau, B * tau
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def _split_delay(delay: float, Ts: float) -> tuple[int, float]:
    """``D = n Ts + delta`` with ``0 <= delta < Ts``; ``delta`` below 1e-9 Ts (rounding) counts as 0."""
    if not np.isfinite(delay) or delay < 0:
        raise ValueError(f"delay must be a finite number >= 0 s, got {delay!r}")
    ratio = delay / Ts
    n = int(np.floor(ratio + 1e-9))
    delta = delay - n * Ts
    if delta < 1e-9 * Ts:
        delta = 0.0
    return n, delta


@dataclass(frozen=True)
class LiftedModel:
    """The lifted closed loop at the sample instants (module docstring).

    Attributes
    ----------
    A : (N, N) ndarray
        ``S_{k+1} = A S_k`` without inputs.
    K : (n_a, N) ndarray
        ``c_k = K S_k + Kq q(t_k)``.
    Kq : (n_a, n_q) ndarray
    B_digital : (N, n_q) ndarray
        Lifted input matrix of ``q(t_k)`` through the sampled inputs (frequency independent part).
    n_plant, n_ctrl, n_hist : int
        Sizes of the blocks of ``S``.
    n_delay : int
        ``n`` of ``D = n Ts + delta``; the command acting over the second part of the interval is
        ``c_{k-n}``.
    Gamma0 : (n, n_a) ndarray
        Hold integral of the second part (the one that uses ``c_{k-n}``).
    """

    A: np.ndarray
    K: np.ndarray
    Kq: np.ndarray
    B_digital: np.ndarray
    n_plant: int
    n_ctrl: int
    n_hist: int
    n_delay: int
    Gamma0: np.ndarray


def lift(loop: SampledDataLoop) -> LiftedModel:
    """The lifted model of ``loop`` at its controller period (module docstring)."""
    p, c = loop.plant, loop.controller
    if c is None:
        raise ValueError("lift needs a digital controller")
    A, Ba = np.asarray(p.A, float), np.asarray(p.Ba, float)
    n, na, m = A.shape[0], Ba.shape[1], c.Ad.shape[0]
    nq = p.Bq.shape[1]
    Ts = float(c.Ts)
    nd, delta = _split_delay(float(c.delay), Ts)
    L = nd + 1 if delta > 0 else nd
    N = n + m + L * na
    # Second part of the interval [t_k + delta, t_{k+1}) and first part [t_k, t_k + delta).
    E_rest, G0 = _zoh(A, Ba, Ts - delta)
    if delta > 0:
        _, G_first = _zoh(A, Ba, delta)
        G1 = E_rest @ G_first
    else:
        G1 = np.zeros_like(G0)
    Phi = expm(A * Ts)

    xs, cs = slice(0, n), slice(n, n + m)

    def hs(j):  # slot of c_{k-j}, j = 1..L
        return slice(n + m + (j - 1) * na, n + m + j * na)

    K = np.zeros((na, N))
    K[:, xs] = c.Dd @ p.Cr
    K[:, cs] = c.Cd
    Kq = c.Dd @ p.Drq
    # c_{k-n} as a row operator on S (and on q for n = 0).
    if nd == 0:
        C_now, C_now_q = K, Kq
    else:
        C_now = np.zeros((na, N))
        C_now[:, hs(nd)] = np.eye(na)
        C_now_q = np.zeros((na, nq))
    Al = np.zeros((N, N))
    Bl = np.zeros((N, nq))
    Al[xs, xs] = Phi
    Al[xs] += G0 @ C_now
    Bl[xs] += G0 @ C_now_q
    if delta > 0:
        Al[xs, hs(nd + 1)] += G1
    Al[cs, xs] = c.Bd @ p.Cr
    Al[cs, cs] = c.Ad
    Bl[cs] = c.Bd @ p.Drq
    if L:
        Al[hs(1)] = K
        Bl[hs(1)] = Kq
        for j in range(2, L + 1):
            Al[hs(j), hs(j - 1)] = np.eye(na)
    return LiftedModel(Al, K, Kq, Bl, n, m, L * na, nd, G0)


def poles(loop: SampledDataLoop) -> np.ndarray:
    """Closed-loop poles: ``z`` (lifted, at ``Ts``) for a sampled loop, ``s`` [rad/s] for a continuous one."""
    if loop.controller is None:
        return np.linalg.eigvals(loop.plant.A)
    return np.linalg.eigvals(lift(loop).A)


def continuous_poles(loop: SampledDataLoop, *, min_abs_z: float = 1e-9) -> np.ndarray:
    """Poles as continuous equivalents ``s`` [rad/s] (``ln(z) / Ts``); poles ``|z| < min_abs_z`` (the pure
    shift registers of a delay, ``s = -inf``) are left out."""
    lam = poles(loop)
    if loop.controller is None:
        return lam
    lam = lam[np.abs(lam) >= min_abs_z]
    return np.log(lam.astype(complex)) / loop.controller.Ts


def spectral_radius(loop: SampledDataLoop) -> float:
    """``max |z|`` of the lifted loop (> 1: unstable); for a continuous loop ``exp(max Re(s) Ts)`` is not
    defined, so the largest real part [1/s] is returned instead."""
    lam = poles(loop)
    if loop.controller is None:
        return float(lam.real.max())
    return float(np.abs(lam).max())


def _input_integral(A: np.ndarray, Bq: np.ndarray, w: float, Ts: float, hold: float = 0.0) -> np.ndarray:
    """``Gamma_q(w)`` (module docstring): the effect on ``x(t_{k+1})`` of the input over ``[t_k, t_{k+1})``
    per ``Q e^{j w t_k}``; continuous (``hold = 0``): ``e^{j w Ts} int_0^Ts e^{(A - j w I) u} du Bq``;
    held over ``h = Ts / N``: ``sum_i e^{j w i h} e^{A (N-1-i) h} Gamma_h`` (Horner over the N steps)."""
    if hold > 0:
        N = _hold_divisor(hold, Ts)
        E, Gh = _zoh(A, Bq, hold)
        G = np.zeros(Gh.shape, dtype=complex)
        for i in range(N):
            G = E @ G + np.exp(1j * w * i * hold) * Gh
        return G
    n = A.shape[0]
    _, G = _zoh(A - 1j * w * np.eye(n), Bq.astype(complex), Ts)
    return np.exp(1j * w * Ts) * G


def _hold_factor(w: np.ndarray, Ts: float, delay: float = 0.0) -> np.ndarray:
    """``(1 - e^{-j w Ts}) / (j w Ts) e^{-j w D}``; 1 at ``w = 0`` (and for ``Ts = 0``: no hold)."""
    w = np.asarray(w, dtype=float)
    x = w * Ts
    out = np.ones_like(w, dtype=complex)
    nz = np.abs(x) > 1e-12
    out[nz] = -np.expm1(-1j * x[nz]) / (1j * x[nz])  # expm1: no cancellation for small w Ts
    return out * np.exp(-1j * w * delay)


def _command_phasors(loop: SampledDataLoop, lifted: LiftedModel, w: float) -> np.ndarray:
    """``C`` (n_a, n_q): command phasor per unit phasor of each system input at ``w`` [rad/s]."""
    return _lifted_phasors(loop, lifted, w)[1]


def _lifted_phasors(loop: SampledDataLoop, lifted: LiftedModel, w: float) -> tuple[np.ndarray, np.ndarray]:
    """``(S, C)``: lifted state (N, n_q) and command (n_a, n_q) phasors at ``t_k`` per unit input phasor."""
    p, c = loop.plant, loop.controller
    Ts = c.Ts
    Bl = lifted.B_digital.astype(complex)
    if np.any(p.Bq):
        Gq = _input_integral(np.asarray(p.A, float), np.asarray(p.Bq, float), w, Ts, loop.input_hold)
        Bl = Bl.copy()
        Bl[:lifted.n_plant] += Gq
    z = np.exp(1j * w * Ts)
    N = lifted.A.shape[0]
    S = np.linalg.solve(z * np.eye(N) - lifted.A, Bl)
    return S, lifted.K @ S + lifted.Kq


def command_response(loop: SampledDataLoop, frequency_hz) -> np.ndarray:
    """Digital command response ``c_k / q`` (n_f, n_a, n_q) at the sample instants, for ``q = Q e^{jwt}``.

    For an excitation added to a command at the sample, its diagonal element is that channel's input
    sensitivity (``c = w + e``: with the loop closed, ``c / e``).
    """
    if loop.controller is None:
        raise ValueError("a loop without a controller has no commands")
    lifted = lift(loop)
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    advance = np.exp(1j * 2 * np.pi * f * loop.input_advance)  # the held value q(t_n + tau)
    return np.stack([_command_phasors(loop, lifted, 2 * np.pi * fk) * a for fk, a in zip(f, advance, strict=True)])


def frequency_response(loop: SampledDataLoop, frequency_hz) -> np.ndarray:
    """FRF (n_f, n_z, n_q) from each system input to the fundamental harmonic of each continuous output.

    ``frequency_hz`` must be > 0 (the plant may have rigid-body poles at ``s = 0``) and away from the
    plant's undamped poles and from the lifted loop's poles on the unit circle.
    """
    p, c = loop.plant, loop.controller
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if np.any(f <= 0):
        raise ValueError("frequencies must be > 0 Hz")
    A = np.asarray(p.A, float)
    n = A.shape[0]
    lifted = lift(loop) if c is not None else None
    out = np.empty((len(f), p.Cz.shape[0], p.Bq.shape[1]), dtype=complex)
    # Fundamental of the held system inputs (1 for continuous ones) and the held value's advance (every
    # path, applied at the end): module docstring.
    held = _hold_factor(2 * np.pi * f, loop.input_hold)
    advance = np.exp(1j * 2 * np.pi * f * loop.input_advance)
    for i, fk in enumerate(f):
        w = 2 * np.pi * fk
        if c is not None:
            a_w = _command_phasors(loop, lifted, w) * _hold_factor(np.array([w]), c.Ts, c.delay)[0]
        else:
            a_w = np.zeros((p.Ba.shape[1], p.Bq.shape[1]), dtype=complex)
        X = np.linalg.solve(1j * w * np.eye(n) - A, p.Ba @ a_w + p.Bq * held[i])
        out[i] = (p.Cz @ X + p.Dza @ a_w + p.Dzq * held[i]) * advance[i]
    return out


def record_response(loop: SampledDataLoop, frequency_hz, output_lag=None) -> np.ndarray:
    """FRF (n_f, n_z, n_q) of the outputs *sampled at the communication points* ``t_n = n h``
    (``h = loop.input_hold > 0``): the fundamental harmonic of the sequence ``z(t_n)``.

    This is what a record at the master's communication points can show of the physical loop: besides
    ``z``'s component at ``w`` it holds the aliases ``w + 2 pi m / h`` that fold onto ``w`` at that sampling
    (the held input's harmonics through the plant; the controller's hold harmonics at multiples of
    ``1 / h``). Exact, by stepping the continuous plant from ``x(t_k)`` (lifted phasor) across the ``N``
    steps of one period with the commands switching at ``t_k + delta`` and the input held per step: in
    steady state ``z(t_k + i h) = Z_i e^{j w t_k}``, so the sequence is ``Z_i e^{-j w i h} e^{j w n h}``
    (``n = k N + i``) and its fundamental is ``(1/N) sum_i Z_i e^{-j w i h}`` (times the advance
    ``e^{j w tau}``). Without a controller ``N = 1``: ``Cz (e^{jwh} I - e^{Ah})^-1 Gamma_h + Dzq``, the ZOH
    equivalent. The command value at a sample instant that coincides with a switch is the new one.

    ``output_lag`` (n_z,) integers, optional: output ``i`` is recorded ``output_lag[i]`` steps late, i.e.
    the record at ``t_n`` holds ``z_i(t_n - lag h)`` (factor ``e^{-j w lag h}``). A pass-through output of
    an FMU (the controller's ``ch_k.v = k_s ch_k.y``) is read after the FMU's step and shows the input set
    before that step: the value of ``t_n`` in the record of ``t_{n+1}`` when the input was set from
    ``t_n`` values.
    """
    p, c = loop.plant, loop.controller
    h = float(loop.input_hold)
    if h <= 0:
        raise ValueError("record_response needs the communication step: loop.held(h) with h > 0")
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if np.any(f <= 0):
        raise ValueError("frequencies must be > 0 Hz")
    A = np.asarray(p.A, float)
    Ba, Bq = np.asarray(p.Ba, float), np.asarray(p.Bq, float)
    n, na, nq = A.shape[0], Ba.shape[1], Bq.shape[1]
    out = np.empty((len(f), p.Cz.shape[0], nq), dtype=complex)
    lag = np.zeros(p.Cz.shape[0]) if output_lag is None else np.asarray(output_lag, dtype=float)
    if lag.shape != (p.Cz.shape[0],):
        raise ValueError(f"output_lag must have one entry per output ({p.Cz.shape[0]}), got shape {lag.shape}")
    # Per frequency and output: the held value's advance and the record's lag.
    shift = np.exp(1j * 2 * np.pi * f[:, None] * (loop.input_advance - lag[None, :] * h))[:, :, None]
    if c is None:
        E, G = _zoh(A, Bq, h)
        for i, fk in enumerate(f):
            X = np.linalg.solve(np.exp(2j * np.pi * fk * h) * np.eye(n) - E, G)
            out[i] = p.Cz @ X + p.Dzq
        return out * shift
    Ts = c.Ts
    N = _hold_divisor(h, Ts)
    nd, delta = _split_delay(float(c.delay), Ts)
    lifted = lift(loop)
    # Pieces of one period [t_k, t_{k+1}): the h steps, the one holding t_k + delta split in two.
    cuts = sorted({i * h for i in range(N)} | ({delta} if delta > 0 else set()) | {Ts})
    pieces = []  # (start, length, step index i, command after the switch?)
    for a0, a1 in zip(cuts[:-1], cuts[1:], strict=True):
        if a1 - a0 > 1e-12 * Ts:
            pieces.append((a0, a1 - a0, min(int(np.floor(a0 / h + 1e-9)), N - 1), a0 >= delta - 1e-12 * Ts))
    B = np.hstack([Ba, Bq])
    steps = {}
    for _, length, _, _ in pieces:
        key = round(length / Ts, 12)
        if key not in steps:
            steps[key] = _zoh(A, B, length)
    for fi, fk in enumerate(f):
        w = 2 * np.pi * fk
        S, C = _lifted_phasors(loop, lifted, w)
        c_new = C * np.exp(-1j * w * nd * Ts)        # c_{k-n}, acting from t_k + delta
        c_old = C * np.exp(-1j * w * (nd + 1) * Ts)  # c_{k-n-1}, before it
        x = S[:n].astype(complex)
        acc = np.zeros((p.Cz.shape[0], nq), dtype=complex)
        for a0, length, i, after in pieces:
            a_now = c_new if after else c_old
            q_now = np.exp(1j * w * i * h) * np.eye(nq)
            if abs(a0 - i * h) <= 1e-12 * Ts:  # a communication point: record z(t_k + i h)
                acc += (p.Cz @ x + p.Dza @ a_now + p.Dzq @ q_now) * np.exp(-1j * w * i * h)
            E, G = steps[round(length / Ts, 12)]
            x = E @ x + G[:, :na] @ a_now + G[:, na:] @ q_now
        out[fi] = acc / N
    return out * shift


def continuous_inputs(loop: SampledDataLoop) -> tuple[str, ...]:
    """Names of the system inputs that reach the continuous plant or a continuous output (``Bq``, ``Dzq``):
    the ones the hold over ``input_hold`` acts on. The others are digital (sampled at ``t_k`` only)."""
    p = loop.plant
    reach = np.any(p.Bq != 0, axis=0) | np.any(p.Dzq != 0, axis=0)
    return tuple(name for name, r in zip(p.inputs, reach, strict=True) if r)


def digital_response(loop: SampledDataLoop, frequency_hz, inputs: list[int]) -> np.ndarray:
    """:func:`command_response` for system inputs that enter only digitally (through ``Drq``, not ``Bq``),
    batched over frequencies: (n_f, n_a, len(inputs)). Used for sensitivity grids of thousands of points."""
    p = loop.plant
    if np.any(p.Bq[:, inputs]):
        raise ValueError("digital_response: an input reaches the continuous plant; use command_response")
    lifted = lift(loop)
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    z = np.exp(1j * 2 * np.pi * f * loop.controller.Ts)
    N = lifted.A.shape[0]
    M = z[:, None, None] * np.eye(N) - lifted.A
    S = np.linalg.solve(M, np.broadcast_to(lifted.B_digital[:, inputs].astype(complex), (len(f), N, len(inputs))))
    advance = np.exp(1j * 2 * np.pi * f * loop.input_advance)[:, None, None]  # the held value q(t_n + tau)
    return (lifted.K @ S + lifted.Kq[:, inputs]) * advance
