"""Six-DOF linear seakeeping of the hull: frequency-domain RAOs and Cummins' equation in the time domain.

Frames, DOF order and wave conventions: :mod:`fmus.ship.hull` and :mod:`fmus.ship.hydrodb`.

Frequency domain (time factor ``exp(-i w t)``)::

    [-w^2 (M + A(w)) - i w (B(w) + B_v) + C + C_s] xi = X(w, beta) a

Time domain, Cummins' equation with the memory integral replaced by the state-space fit of
:mod:`fmus.ship.radiation`::

    (M + A_inf) xi'' + mu + B_v xi' + (C + C_s) xi = F_wave(t),   mu = C_r x_r,  x_r' = A_r x_r + B_r xi'

Additions to the potential-flow model, both stated and both in the RAO as well:

- ``B_v``: linear viscous roll damping, a fraction ``roll_damping_ratio`` of critical at the roll natural
  frequency, ``B44_v = 2 zeta sqrt(C44 (I44 + A44(w_r)))`` (BEM roll damping is wave radiation only;
  bilge keels and eddies dominate in reality);
- ``C_s`` and its damping: a weak station-keeping spring in surge, sway and yaw (natural period
  ``station_keeping_period``, damping ratio ``station_keeping_damping``), standing for mooring or
  autopilot: without it these DOFs have no restoring force and the time-domain record drifts without bound
  from any start transient. At wave period ``T_w`` (ratio ``r = T_w / T_s``) it changes the amplitude of
  these DOFs by ``1 - |1 - r^2 - 2 i zeta r|`` (< 0.1 % for the defaults) but their phase by
  ``atan(2 zeta r / (1 - r^2))``: 3 deg at 8 s, 6 deg at 15 s, 12 deg at 30 s. A smaller ratio would let
  start transients linger (time constant ``T_s / (2 pi zeta)`` = 45 s for the defaults).

Time integration: the whole model is linear; the state ``z = [xi, xi', x_r]`` is advanced exactly for a
wave force varying linearly over the step (first-order hold, matrix exponential of the augmented system),
re-discretised only when the step size changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from fmus.errors import DefinitionError
from fmus.ship.hydrodb import HydroDatabase
from fmus.ship.radiation import RadiationStateSpace, fit_radiation
from fmus.ship.waves import WaveComponents

HORIZONTAL = (0, 1, 5)   # surge, sway, yaw


@dataclass(frozen=True)
class SeakeepingOptions:
    """Stated modelling choices (see module docstring).

    Attributes
    ----------
    roll_damping_ratio : float
        Viscous roll damping as a fraction of critical [-].
    station_keeping_period : float
        Natural period of the surge/sway/yaw soft spring [s].
    station_keeping_damping : float
        Its damping ratio [-].
    fit_tolerance : float
        Target relative error of each radiation-kernel fit [-].
    """

    roll_damping_ratio: float = 0.05
    station_keeping_period: float = 200.0
    station_keeping_damping: float = 0.7
    fit_tolerance: float = 0.03


@dataclass(frozen=True)
class ShipMotion:
    """Rigid-body motion at the centre of gravity at one instant.

    Attributes
    ----------
    position, velocity, acceleration : (6,) ndarray
        [m, rad], [m/s, rad/s], [m/s^2, rad/s^2] in DOF order surge, sway, heave, roll, pitch, yaw.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def _roll_natural_frequency(db: HydroDatabase) -> float:
    """Undamped uncoupled roll natural frequency [rad/s]: fixed point of w^2 = C44 / (I44 + A44(w))."""
    c44, i44 = db.hydrostatic_stiffness[3, 3], db.mass_matrix[3, 3]
    w = math.sqrt(c44 / (i44 + db.added_mass_inf[3, 3]))
    for _ in range(50):
        a44 = np.interp(w, db.omega, db.added_mass[:, 3, 3])
        w = math.sqrt(c44 / (i44 + a44))
    return w


class Seakeeping:
    """Linear seakeeping model of one hull built from its :class:`HydroDatabase`.

    Parameters
    ----------
    db : HydroDatabase
    options : SeakeepingOptions, optional (keyword-only)
    """

    def __init__(self, db: HydroDatabase, *, options: SeakeepingOptions | None = None):
        self.db = db
        self.options = options or SeakeepingOptions()
        o = self.options
        for name in ("roll_damping_ratio", "station_keeping_damping"):
            if not (getattr(o, name) >= 0 and math.isfinite(getattr(o, name))):
                raise DefinitionError(None, name, f"must be >= 0, got {getattr(o, name)}")
        if not (o.station_keeping_period > 0):
            raise DefinitionError(None, "station_keeping_period", f"must be > 0 s, got "
                                  f"{o.station_keeping_period}")
        self.mass_total = db.mass_matrix + db.added_mass_inf          # M + A_inf
        self.stiffness = db.hydrostatic_stiffness.copy()
        self.damping_extra = np.zeros((6, 6))
        w_s = 2 * math.pi / o.station_keeping_period
        for k in HORIZONTAL:
            m_k = self.mass_total[k, k]
            self.stiffness[k, k] += m_k * w_s**2
            self.damping_extra[k, k] += 2 * o.station_keeping_damping * m_k * w_s
        self.roll_natural_frequency = _roll_natural_frequency(db)
        a44 = np.interp(self.roll_natural_frequency, db.omega, db.added_mass[:, 3, 3])
        self.damping_extra[3, 3] += 2 * o.roll_damping_ratio * math.sqrt(
            db.hydrostatic_stiffness[3, 3] * (db.mass_matrix[3, 3] + a44))
        self.radiation: RadiationStateSpace = fit_radiation(
            db.omega, db.added_mass, db.radiation_damping, db.added_mass_inf, tolerance=o.fit_tolerance)
        self._build_state_space()

    # ------------------------------------------------------------------ frequency domain
    def rao(self, omega, heading: float) -> np.ndarray:
        """Motion per metre of wave amplitude, complex (n, 6) [m/m, rad/m], time factor exp(-i w t).

        ``xi(t) = Re(a RAO exp(-i w t))`` for the wave ``eta = a cos(w t)`` at the origin.
        """
        w = self.db.check_omega(omega)
        a, b = self.db.coefficients(w)
        x = self.db.excitation_force(w, heading)
        out = np.empty((w.size, 6), dtype=complex)
        for k, wk in enumerate(w):
            z = -wk**2 * (self.db.mass_matrix + a[k]) - 1j * wk * (b[k] + self.damping_extra) + self.stiffness
            out[k] = np.linalg.solve(z, x[k])
        return out

    def natural_periods(self) -> dict[str, float]:
        """Uncoupled undamped natural periods [s] of heave, roll and pitch (fixed point in A(w))."""
        out = {}
        for name, k in (("heave", 2), ("roll", 3), ("pitch", 4)):
            c, m = self.db.hydrostatic_stiffness[k, k], self.db.mass_matrix[k, k]
            w = math.sqrt(c / (m + self.db.added_mass_inf[k, k]))
            for _ in range(100):
                w = math.sqrt(c / (m + np.interp(w, self.db.omega, self.db.added_mass[:, k, k])))
            out[name] = 2 * math.pi / w
        return out

    # ------------------------------------------------------------------ time domain
    def _build_state_space(self):
        r = self.radiation
        n_r = r.n_states
        n = 12 + n_r
        minv = np.linalg.inv(self.mass_total)
        a = np.zeros((n, n))
        a[0:6, 6:12] = np.eye(6)
        a[6:12, 0:6] = -minv @ self.stiffness
        a[6:12, 6:12] = -minv @ self.damping_extra
        a[6:12, 12:] = -minv @ r.C
        a[12:, 6:12] = r.B
        a[12:, 12:] = r.A
        b = np.zeros((n, 6))
        b[6:12] = minv
        self.A, self.B, self._minv = a, b, minv
        eig = np.linalg.eigvals(a)
        if np.max(eig.real) > 1e-9:
            raise DefinitionError(self.db.source or None, "radiation", "the fitted Cummins model is "
                                  f"unstable (eigenvalue real part {np.max(eig.real):.3g} 1/s)")
        self._disc_h = None

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def discretize(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact first-order-hold discretisation over ``h`` [s].

        Returns ``(Phi, G0, G1)`` with ``z_k+1 = Phi z_k + G0 F_k + G1 (F_k+1 - F_k) / h``.
        """
        if not (h > 0 and math.isfinite(h)):
            raise DefinitionError(None, "step_size", f"must be > 0 s, got {h}")
        # communication points t_k = t0 + k h differ by h only to round-off: reuse the discretisation then
        if self._disc_h is None or abs(h - self._disc_h) > 1e-9 * h:
            n, m = self.n_states, 6
            big = np.zeros((n + 2 * m, n + 2 * m))
            big[:n, :n] = self.A
            big[:n, n:n + m] = self.B
            big[n:n + m, n + m:] = np.eye(m)
            e = expm(big * h)
            self._disc = (e[:n, :n], e[:n, n:n + m], e[:n, n + m:])
            self._disc_h = h
        return self._disc

    def advance(self, z: np.ndarray, force_start: np.ndarray, force_end: np.ndarray, h: float) -> np.ndarray:
        """State after one step ``h`` [s] from ``z`` (n_states,) under a wave force (6,) [N, N m] varying
        linearly from ``force_start`` to ``force_end`` (exact for that force)."""
        phi, g0, g1 = self.discretize(h)
        return phi @ z + g0 @ force_start + g1 @ ((force_end - force_start) / h)

    def acceleration(self, z: np.ndarray, force: np.ndarray) -> np.ndarray:
        """xi'' (6,) from the state and the wave force (Cummins' equation solved for the acceleration)."""
        return self._minv @ (force - self.stiffness @ z[0:6] - self.damping_extra @ z[6:12]
                             - self.radiation.C @ z[12:])

    def wave_force(self, waves: WaveComponents, t) -> np.ndarray:
        """Wave excitation force (n_t, 6) [N, N m] at times ``t`` [s] for a set of wave components.

        ``F(t) = Re sum_k a_k X(w_k, beta) exp(-i (w_k t + phi_k))``, matching ``eta = sum a_k cos(w_k t +
        phi_k)``. Components outside the database's frequency range raise :class:`DefinitionError`.
        """
        amp = waves.amplitude * np.exp(-1j * waves.phase)
        x = self.db.excitation_force(waves.omega, waves.heading) * amp[:, None]
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.real(np.exp(-1j * np.multiply.outer(t, waves.omega)) @ x)

    def simulate(self, waves: WaveComponents, *, step_size: float, n_steps: int) -> dict[str, np.ndarray]:
        """Run from rest for ``n_steps`` steps of ``step_size`` [s]; times from an integer counter.

        Returns
        -------
        dict with ``time`` (n+1,), ``position``, ``velocity``, ``acceleration`` (n+1, 6).
        """
        t = np.arange(n_steps + 1) * step_size
        f = self.wave_force(waves, t)
        z = np.zeros(self.n_states)
        pos = np.empty((t.size, 6))
        vel = np.empty((t.size, 6))
        acc = np.empty((t.size, 6))
        for k in range(t.size):
            if k:
                z = self.advance(z, f[k - 1], f[k], step_size)
            pos[k], vel[k] = z[0:6], z[6:12]
            acc[k] = self.acceleration(z, f[k])
        return {"time": t, "position": pos, "velocity": vel, "acceleration": acc}


class SeakeepingStepper:
    """Step-by-step time integration of a :class:`Seakeeping` model (the FMU's inner loop).

    Parameters
    ----------
    model : Seakeeping
    waves : WaveComponents
        The sea state; the wave force is evaluated at each communication point.
    start_time : float, optional
        Time of the initial state (at rest) [s].
    """

    def __init__(self, model: Seakeeping, waves: WaveComponents, *, start_time: float = 0.0):
        self.model = model
        self.waves = waves
        # precompute complex amplitudes once: no allocation beyond small arrays per step
        self._x = model.db.excitation_force(waves.omega, waves.heading) * (
            waves.amplitude * np.exp(-1j * waves.phase))[:, None]
        self.time = float(start_time)
        self.z = np.zeros(model.n_states)
        self.force = self._force(self.time)

    def _force(self, t: float) -> np.ndarray:
        return np.real(np.exp(-1j * self.waves.omega * t) @ self._x)

    def motion(self) -> ShipMotion:
        z = self.z
        return ShipMotion(z[0:6].copy(), z[6:12].copy(), self.model.acceleration(z, self.force))

    def step(self, t_end: float) -> ShipMotion:
        """Advance from the current time to ``t_end`` [s] (one exact FOH step); return the motion there."""
        h = t_end - self.time
        if h <= 0:
            return self.motion()
        f_new = self._force(t_end)
        self.z = self.model.advance(self.z, self.force, f_new, h)
        self.force, self.time = f_new, t_end
        return self.motion()
