"""Campbell diagram and critical speeds (crossings of whirl frequencies with the 1X line).

For an FE model the eigenproblem at each speed is solved in a fixed Ritz basis: the lowest ``n_basis``
undamped modes of ``(K_sym, M)`` at a reference speed (the symmetric part of the stiffness; the
cross-coupled, damping and gyroscopic terms are projected onto it). With ``n_basis`` well above the number
of modes reported this reproduces the full first-order solution of the low modes (checked in the tests)
at a fraction of the cost; ``n_basis=None`` solves the full problem at every speed.

Critical speeds: modes are tracked from speed to speed by eigenvalue matching; a sign change of
``f_k(Omega) - Omega / 2 pi`` along track ``k`` between two speeds is a crossing, located by linear
interpolation. Forward-whirl crossings are the critical speeds; backward-whirl crossings are reported
separately (they matter with anisotropic supports). Modes without a whirl direction count as forward in
planar models; axial and torsion modes never count. Crossings of modes with a damping ratio above
``max_damping_ratio`` (no resonance peak) are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from fmus.rotor._threads import single_thread_blas
from fmus.rotor.assembly import RotorModel
from fmus.rotor.linear import LinearRotorModel
from fmus.rotor.modal import classify, dof_group_shares, first_order_eig, ritz_basis, whirl_indices

RPM = 2 * np.pi / 60


@dataclass(frozen=True)
class CampbellResult:
    """Whirl frequencies against speed.

    Attributes
    ----------
    speeds : (s,) ndarray
        Spin speeds [rad/s].
    frequency_hz, damping_ratio : (s, m) ndarray
        The ``m`` lowest modes at each speed (NaN-padded). Columns are mode tracks: sorted by frequency
        at the first speed, then following each mode by eigenvalue matching (sort a row to get the
        ascending frequencies at one speed).
    whirl : (s, m) ndarray of str
    critical_speeds_rpm : (c,) ndarray
        Forward-whirl crossings with 1X, ascending [rpm].
    backward_crossings_rpm : ndarray
        Backward-whirl crossings with 1X [rpm].
    """

    speeds: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    whirl: np.ndarray
    critical_speeds_rpm: np.ndarray
    backward_crossings_rpm: np.ndarray

    @property
    def speeds_rpm(self) -> np.ndarray:
        return self.speeds / RPM

    def to_dict(self) -> dict:
        return {
            "critical_speeds_rpm": self.critical_speeds_rpm.tolist(),
            "backward_crossings_rpm": self.backward_crossings_rpm.tolist(),
            "speeds_rpm": self.speeds_rpm.tolist(),
            "frequency_hz": np.where(np.isnan(self.frequency_hz), None, self.frequency_hz).tolist(),
            "damping_ratio": np.where(np.isnan(self.damping_ratio), None, self.damping_ratio).tolist(),
            "whirl": self.whirl.tolist(),
        }


def campbell(
    model, speeds, *, n_modes: int = 12, n_basis: int | None = 60, max_damping_ratio: float = 0.5
) -> CampbellResult:
    """Campbell diagram of ``model`` over ``speeds`` [rad/s].

    Parameters
    ----------
    model : RotorModel or LinearRotorModel
    speeds : array_like, shape (s,)
        Spin speeds [rad/s], ascending.
    n_modes : int, keyword-only
        Number of lowest modes tracked.
    n_basis : int or None, keyword-only
        Ritz basis size for FE models (``None``: full problem each speed). Ignored for state-space models.
    max_damping_ratio : float, keyword-only
        Crossings of modes more damped than this are not critical speeds (no resonance peak).

    Notes
    -----
    Modes are tracked from speed to speed by matching eigenvalues (minimum total distance in the
    complex plane, ``scipy.optimize.linear_sum_assignment``), so a track is one physical mode even where
    frequencies cross or veer. A crossing counts as forward/backward when the mode has that whirl at both
    ends of the speed interval; modes of planar models (whirl "none") count as forward, axial and torsion
    modes of 6-DOF models never count.
    """
    from scipy.optimize import linear_sum_assignment

    speeds = np.asarray(speeds, float)
    s = speeds.size
    freq = np.full((s, n_modes), np.nan)
    zeta = np.full((s, n_modes), np.nan)
    whirl = np.full((s, n_modes), "none", dtype=object)
    prev = None
    planar = isinstance(model, LinearRotorModel) and not any(o.endswith(".y") for o in model.outputs)
    with single_thread_blas():
        solve = _solver(model, n_basis, speeds)
        rows = [solve(w) for w in speeds]
    for i, (lam, h, shares) in enumerate(rows):
        res = classify(lam, whirl_index=h, shares=shares)
        k = min(n_modes, res.frequency_hz.size)
        ev = res.eigenvalues[:k]
        order = np.arange(k)
        if prev is not None and k == prev.size:
            cost = np.abs(prev[:, None] - ev[None, :])
            _, order = linear_sum_assignment(cost)
        prev = ev[order]
        freq[i, :k] = res.frequency_hz[:k][order]
        zeta[i, :k] = res.damping_ratio[:k][order]
        whirl[i, :k] = np.array(res.whirl[:k], dtype=object)[order]
    whirl = whirl.astype(str)
    fw = _crossings(
        speeds, freq, zeta, whirl, ("forward", "none") if planar else ("forward",), max_damping_ratio
    )
    bw = _crossings(speeds, freq, zeta, whirl, ("backward",), max_damping_ratio)
    return CampbellResult(speeds, freq, zeta, whirl, fw / RPM, bw / RPM)


def _solver(model, n_basis, speeds):
    if isinstance(model, LinearRotorModel):
        from fmus.rotor.modal import _linear_xy

        def solve(w):
            lam, vec = sla.eig(model.A(w))
            X, Y = _linear_xy(model, vec)
            return lam, (whirl_indices(X, Y) if X is not None else None), None

        return solve
    if not isinstance(model, RotorModel):
        raise TypeError(f"campbell() needs a RotorModel or LinearRotorModel, got {type(model).__name__}")
    ix = np.arange(model.n_nodes) * len(model.dof_names)
    if n_basis is None or n_basis >= model.n_dofs:

        def solve(w):
            M, C, G, K = model.matrices(w)
            lam, vec = first_order_eig(M, C + w * G, K)
            return lam, whirl_indices(vec[ix], vec[ix + 1]), dof_group_shares(model, vec)

        return solve
    phi = ritz_basis(model, n_basis, speed=float(np.median(speeds)))
    Mr = phi.T @ model.M @ phi
    Gr = phi.T @ model.G @ phi
    constant = None if model.speed_dependent else (phi.T @ model.C0 @ phi, phi.T @ model.K0 @ phi)

    def solve(w):
        if constant is None:
            _, C, _, K = model.matrices(w)
            Cr, Kr = phi.T @ C @ phi, phi.T @ K @ phi
        else:
            Cr, Kr = constant
        lam, vec = first_order_eig(Mr, Cr + w * Gr, Kr)
        full = phi @ vec
        return lam, whirl_indices(full[ix], full[ix + 1]), dof_group_shares(model, full)

    return solve


def _crossings(speeds, freq, zeta, whirl, kinds, max_zeta):
    """Speeds [rad/s] where a tracked mode of whirl in ``kinds`` crosses the 1X line."""
    g = freq - (speeds / (2 * np.pi))[:, None]
    out = []
    for k in range(freq.shape[1]):
        for i in range(speeds.size - 1):
            a, b = g[i, k], g[i + 1, k]
            if not (np.isfinite(a) and np.isfinite(b) and a > 0 >= b):
                continue
            if whirl[i, k] in kinds and whirl[i + 1, k] in kinds and zeta[i, k] <= max_zeta:
                out.append(speeds[i] + (speeds[i + 1] - speeds[i]) * a / (a - b))
    return np.sort(np.array(out))
