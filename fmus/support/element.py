"""The viscoelastic ring support as a dynamic element: frequency domain, state space and time stepping.

Directions and signs. The element connects the stator (inner body) to the housing. Its inputs are the
relative motion *stator minus housing* in four directions, ordered ``(x, y, tilt_x, tilt_y)``
[m, m, rad, rad] (tilts are rotations about the x and y axes), and its outputs are the generalized forces
*on the stator* ``(Fx, Fy, Mx, My)`` [N, N, N m, N m]; the housing receives the opposite. No coupling
between directions: the element acts at its own axial station (lever arms belong to the rotor model).

Material law per direction (geometric factor ``g`` from :class:`~fmus.support.ring.RingGeometry`), with the
internal variable ``q_n`` = displacement of the n-th Maxwell dashpot (the seed's inner states ``y_n``)::

    dq_n/dt = (u - q_n) / tau_n                                  n = 1..N
    F       = -g [ (E0 + sum E_n) u - sum E_n q_n ]

which is exactly ``F = -g E*(s) u`` with the Prony ``E*``; so ``complex_stiffness = g E*(w, T)`` and the
force on the stator is ``-k* u``. At fixed temperature the ODEs are linear: :class:`ViscoelasticElement`
integrates them exactly over a step for the cubic Hermite interpolation of the relative displacement and
velocity at the two ends of the step (exact for cubic inputs; for a sine sampled ``n`` times per period the
force error is O(n^-4)). Temperature enters through ``tau_n -> a_T tau_n`` and ``E -> k_T E`` and may
change between steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.support.material import Material
from fmus.support.prony import PronySeries
from fmus.support.ring import RingGeometry

DIRECTIONS = ("x", "y", "tilt_x", "tilt_y")


@dataclass(frozen=True)
class ViscoelasticSupport:
    """Parameters of one ring damper: material + geometry.

    Attributes
    ----------
    material : Material
    geometry : RingGeometry
    """

    material: Material
    geometry: RingGeometry

    @property
    def factors(self) -> np.ndarray:
        """Geometric factors ``(g_r, g_r, g_t, g_t)`` [m, m, m^3, m^3], shape (4,)."""
        g = self.geometry
        return np.array([g.radial_factor, g.radial_factor, g.tilt_factor, g.tilt_factor])


def complex_stiffness(
    support: ViscoelasticSupport, omega, temperature: float, *, direction: str = "radial"
) -> np.ndarray:
    """Complex stiffness ``k*(w) = g E*(w, T)`` of one direction.

    Parameters
    ----------
    support : ViscoelasticSupport
    omega : float or ndarray
        Angular frequency [rad/s].
    temperature : float
        Damper temperature [K].
    direction : {"radial", "tilt", "axial"}
        ``radial`` -> [N/m] (x and y), ``tilt`` -> [N m/rad], ``axial`` -> [N/m].

    Returns
    -------
    ndarray of complex, shape of ``omega``
        Force on the stator is ``-k* u`` for a harmonic relative displacement ``u``.
    """
    return support.geometry.factor(direction) * support.material.complex_modulus(omega, temperature)


def element_state_space(support: ViscoelasticSupport, temperature: float):
    """Continuous state space of the element at fixed ``temperature`` [K].

    Returns
    -------
    A : (4N, 4N) ndarray
        ``-diag(1/tau_n)`` per direction [1/s]; states ordered direction-major ``[x: q_1..q_N, y: ..., ...]``
        [m or rad].
    B : (4N, 4) ndarray
        ``1/tau_n`` [1/s]; inputs relative ``(x, y, tilt_x, tilt_y)`` [m, m, rad, rad].
    C : (4, 4N) ndarray
        ``g E_n`` [N/m or N m/rad].
    D : (4, 4) ndarray
        ``-g (E0 + sum E_n)``; outputs forces on the stator ``(Fx, Fy, Mx, My)`` [N, N, N m, N m].

    Notes
    -----
    The transfer function is ``C (sI - A)^-1 B + D = -diag(g) E*(s)``.
    """
    p = support.material.at_temperature(temperature)
    g = support.factors
    rate = 1.0 / p.relaxation_times
    A = np.kron(np.eye(4), np.diag(-rate))
    B = np.kron(np.eye(4), rate[:, None])
    C = np.kron(np.diag(g), p.moduli[None, :])
    D = -np.diag(g) * p.instantaneous_modulus
    return A, B, C, D


def hermite_weights(step_size: float, tau: np.ndarray) -> np.ndarray:
    """Weights ``W_j = (1/tau) int_0^h exp(-sigma/tau) sigma^j dsigma = tau^j gamma(j+1, h/tau)``, j = 0..3.

    Parameters
    ----------
    step_size : float
        ``h`` [s].
    tau : (N,) ndarray
        Relaxation times [s].

    Returns
    -------
    (4, N) ndarray
        ``W_0`` [-], ``W_1`` [s], ``W_2`` [s^2], ``W_3`` [s^3]. Computed by the power series of the lower
        incomplete gamma function for ``h/tau < 1`` (the closed form cancels there) and by the closed form
        ``j! (1 - exp(-r) sum_{i<=j} r^i/i!)`` otherwise.
    """
    h = float(step_size)
    r = h / tau
    out = np.empty((4, tau.size))
    small = r < 1.0
    rs = r[small]
    k = np.arange(25)[:, None]
    fact = np.cumprod(np.concatenate([[1.0], np.arange(1, 25)]))[:, None]
    terms = (-rs[None, :]) ** k / fact  # (-r)^k / k!
    big = ~small
    rb, e = r[big], np.exp(-r[big])
    partial, rpow, jfact = np.zeros_like(rb), np.ones_like(rb), 1.0
    for j in range(4):
        # series: gamma(j+1, r) = r^(j+1) sum_k (-r)^k / (k! (j+1+k))
        out[j, small] = rs ** (j + 1) * np.sum(terms / (j + 1 + k), axis=0)
        if j:
            jfact *= j
            rpow = rpow * rb / j
        partial = partial + rpow
        out[j, big] = jfact * (1.0 - e * partial)
        out[j] *= tau**j
    return out


class ViscoelasticElement:
    """Time-domain ring damper with ``N`` internal states per direction (exact update over a step).

    Parameters
    ----------
    support : ViscoelasticSupport
    temperature : float
        Initial temperature [K].

    Notes
    -----
    State ``q`` has shape (4, N) [m, m, rad, rad], zero at construction (memory-free: the element was never
    deformed); :meth:`relax` sets it to a displacement held forever. :meth:`advance` integrates the internal
    ODEs exactly for the cubic Hermite input through the displacements and velocities at both ends of the
    step (exact for cubic inputs, error O(h^4) for smooth ones); :meth:`propagate` gives the states after a
    step without committing them (e.g. to evaluate a tentative step). The update weights are recomputed
    only when the temperature or the step size changes.
    """

    def __init__(self, support: ViscoelasticSupport, *, temperature: float):
        self.support = support
        self.factors = support.factors
        self.q = np.zeros((4, support.material.prony.n_terms))
        self._key = None
        self._out_of_range = False
        self.temperature = None
        self.set_temperature(temperature)

    def set_temperature(self, temperature: float) -> None:
        """Update the temperature [K]; moduli and relaxation times follow (warns once outside the range)."""
        temperature = float(temperature)
        if self.temperature == temperature:
            return
        inside = self._inside(temperature)
        if not inside and not self._out_of_range:  # warn once per excursion, not at every step
            self.support.material.check_temperature(temperature, stacklevel=2)
        self._out_of_range = not inside
        self.temperature = temperature
        self.prony: PronySeries = self.support.material.at_temperature(temperature, check=False)
        self.instantaneous_stiffness = self.factors * self.prony.instantaneous_modulus  # (4,)
        self.term_stiffness = self.factors[:, None] * self.prony.moduli[None, :]  # (4, N)
        self._key = None

    def _inside(self, temperature: float) -> bool:
        r = self.support.material.temperature_range
        return r is None or r[0] <= temperature <= r[1]

    def relax(self, displacement) -> None:
        """Set the internal states as if ``displacement`` (4,) had been held forever (dashpots at rest)."""
        self.q[:] = np.asarray(displacement, dtype=float)[:, None]

    def forces(self, displacement, q=None) -> np.ndarray:
        """Generalized forces on the stator ``(Fx, Fy, Mx, My)`` [N, N, N m, N m], shape (4,).

        Parameters
        ----------
        displacement : (4,) array_like
            Relative displacement [m, m, rad, rad].
        q : (4, N) ndarray, optional
            Internal states to use instead of the element's own (e.g. from :meth:`propagate`).
        """
        q = self.q if q is None else q
        u = np.asarray(displacement, dtype=float)
        return -(self.instantaneous_stiffness * u - np.einsum("dn,dn->d", self.term_stiffness, q))

    def _weights(self, h: float):
        """Per-term coefficients of ``q(t1) = a q(t0) + c_u0 u0 + c_v0 v0 + c_u1 u1 + c_v1 v1``.

        Writing the Hermite input backwards from the step end, ``u(t1 - s) = u1 - v1 s + d2 s^2 + d3 s^3``
        with ``d2 = 3 (u0 - u1)/h^2 + (v0 + 2 v1)/h`` and ``d3 = 2 (u1 - u0)/h^3 - (v0 + v1)/h^2``, the exact
        solution is ``a q0 + W0 u1 - W1 v1 + W2 d2 + W3 d3`` (:func:`hermite_weights`); collected by input.
        """
        key = (h, self.temperature)
        if key != self._key:
            tau = self.prony.relaxation_times
            w0, w1, w2, w3 = hermite_weights(h, tau)
            self._coef = (
                np.exp(-h / tau),  # a
                3.0 * w2 / h**2 - 2.0 * w3 / h**3,  # u0
                w2 / h - w3 / h**2,  # v0
                w0 - 3.0 * w2 / h**2 + 2.0 * w3 / h**3,  # u1
                -w1 + 2.0 * w2 / h - w3 / h**2,  # v1
            )
            self._key = key
        return self._coef

    def propagate(self, u0, v0, u1, v1, step_size: float) -> np.ndarray:
        """Internal states after a step, without committing them.

        Parameters
        ----------
        u0, v0 : (4,) array_like
            Relative displacement [m, m, rad, rad] and velocity [m/s, m/s, rad/s, rad/s] at the step start.
        u1, v1 : (4,) array_like
            The same at the step end.
        step_size : float
            ``h`` > 0 [s].

        Returns
        -------
        (4, N) ndarray
        """
        a, c_u0, c_v0, c_u1, c_v1 = self._weights(float(step_size))
        u0, v0, u1, v1 = (np.asarray(x, dtype=float)[:, None] for x in (u0, v0, u1, v1))
        return a * self.q + c_u0 * u0 + c_v0 * v0 + c_u1 * u1 + c_v1 * v1

    def advance(self, u0, v0, u1, v1, step_size: float) -> None:
        """Commit a step: ``q <- propagate(u0, v0, u1, v1, step_size)`` (arguments as there)."""
        self.q = self.propagate(u0, v0, u1, v1, step_size)
