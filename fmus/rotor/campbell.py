"""Campbell diagram and critical speeds (crossings of whirl frequencies with the 1X line).

Eigen-solution per speed. FE models: :class:`fmus.rotor.eigensolve.LowModeSolver`, a Ritz solve in the
lowest ``n_basis`` undamped modes of ``(sym K, M)`` at the median speed, enlarged by preconditioned residuals
until every tracked mode's estimated relative eigenvalue error is below ``tol`` (else the full first-order
problem is solved); ``n_basis=None`` solves the full problem at every speed. State-space models: ``eig``
of ``A(Omega)``.

Overdamped modes (real eigenvalues, and pairs with damping ratio above
:data:`fmus.rotor.eigensolve.OVERDAMPED_ZETA` = 0.999, i.e. about to split into two real ones) are never
modes of the diagram: only oscillatory eigenvalues are candidates, the ``n_modes + max(2, n_modes // 4)``
lowest at each speed.

Tracking: a track follows one mode from speed to speed by shape continuity, the modal assurance criterion
``MAC(a, b) = |a^H b|^2 / (|a|^2 |b|^2)`` of the eigenvectors at consecutive speeds (assignment maximizing
the MAC, eigenvalue distance as a small tie-breaker), so a track stays one physical mode where frequencies
cross or veer, and does not jump to another mode when one leaves or enters the candidate set (a track
without a match of MAC >= 0.3 -- a planar standstill mode has MAC 0.5 with each of its whirling successors --
starts a new segment on an unused low mode, across which no crossing counts, or has no mode there: NaN).
``continuity[i, k]`` is the MAC of track ``k`` between speeds ``i`` and ``i + 1``.

Critical speeds: a sign change of ``g_k(Omega) = f_k(Omega) - Omega / 2 pi`` along track ``k`` between two
speeds, with shape continuity ``MAC >= mac_min`` (a lower MAC means the track changed mode there: no
crossing, no phantom), is refined by root finding (Brent) on ``g`` of that mode, solved at each trial speed
(the mode picked by MAC with the interval's end shapes). The result does not depend on the speed grid
beyond the root finder's tolerance (1e-9 relative) and the eigen-solution's (``tol``). It counts as forward
(backward) when the mode whirls forward (backward) at the root; modes of planar models (whirl "none") count
as forward; axial and torsion modes of 6-DOF models never count. Crossings of modes with a damping ratio
above ``max_damping_ratio`` at the root (no resonance peak) are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq, linear_sum_assignment

from fmus.rotor._threads import single_thread_blas
from fmus.rotor.assembly import RotorModel
from fmus.rotor.eigensolve import DEFAULT_TOL, LowModeSolver, wanted_indices
from fmus.rotor.linear import LinearRotorModel
from fmus.rotor.modal import MODE_KINDS, WHIRL_TOL, dof_group_shares, whirl_indices

RPM = 2 * np.pi / 60
MAC_MIN = 0.5  # shape continuity for a crossing to count
ASSIGN_MIN = 0.3  # a planar standstill mode has MAC 0.5 with each of its whirling successors


@dataclass(frozen=True)
class CampbellResult:
    """Whirl frequencies against speed.

    Attributes
    ----------
    speeds : (s,) ndarray
        Spin speeds [rad/s].
    frequency_hz, damping_ratio : (s, m) ndarray
        ``m = n_modes`` mode tracks (NaN where a track has no mode). Columns are sorted by frequency at
        the first speed, then follow each mode by shape continuity (sort a row to get the ascending
        frequencies at one speed).
    whirl : (s, m) ndarray of str
    critical_speeds_rpm : (c,) ndarray
        Forward-whirl crossings with 1X, ascending [rpm].
    backward_crossings_rpm : ndarray
        Backward-whirl crossings with 1X [rpm].
    error_estimate : (s, m) ndarray or None
        Estimated relative eigenvalue error of each tracked mode [-] (0 for full solves).
    continuity : (s - 1, m) ndarray or None
        MAC of each track between consecutive speeds [-].
    solver : str
        How the modes were solved ("ritz (tol ...)", "full", "state space").
    """

    speeds: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    whirl: np.ndarray
    critical_speeds_rpm: np.ndarray
    backward_crossings_rpm: np.ndarray
    error_estimate: np.ndarray | None = None
    continuity: np.ndarray | None = None
    solver: str = ""

    @property
    def speeds_rpm(self) -> np.ndarray:
        return self.speeds / RPM

    def to_dict(self) -> dict:
        def clean(a):
            return np.where(np.isnan(a), None, a).tolist()

        out = {
            "critical_speeds_rpm": self.critical_speeds_rpm.tolist(),
            "backward_crossings_rpm": self.backward_crossings_rpm.tolist(),
            "speeds_rpm": self.speeds_rpm.tolist(),
            "frequency_hz": clean(self.frequency_hz),
            "damping_ratio": clean(self.damping_ratio),
            "whirl": self.whirl.tolist(),
            "solver": self.solver,
        }
        if self.error_estimate is not None:
            e = self.error_estimate[np.isfinite(self.error_estimate)]
            out["max_error_estimate"] = float(e.max()) if e.size else None
        return out


@dataclass
class _Modes:
    """Candidate modes at one speed: eigenvalues (k,), unit shapes (n, k), whirl, kind, error (k,)."""

    lam: np.ndarray
    shapes: np.ndarray
    whirl: np.ndarray
    kind: np.ndarray
    error: np.ndarray


def campbell(
    model,
    speeds,
    *,
    n_modes: int = 12,
    n_basis: int | None = 60,
    max_damping_ratio: float = 0.5,
    tol: float = DEFAULT_TOL,
) -> CampbellResult:
    """Campbell diagram of ``model`` over ``speeds`` [rad/s].

    Parameters
    ----------
    model : RotorModel or LinearRotorModel
    speeds : array_like, shape (s,)
        Spin speeds [rad/s], ascending.
    n_modes : int, keyword-only
        Number of mode tracks (the lowest oscillatory modes at the first speed).
    n_basis : int or None, keyword-only
        Initial Ritz basis size for FE models (``None``: full problem at each speed). Ignored for
        state-space models.
    max_damping_ratio : float, keyword-only
        Crossings of modes more damped than this are not critical speeds (no resonance peak).
    tol : float, keyword-only
        Relative eigenvalue accuracy of the Ritz solve (see :mod:`fmus.rotor.eigensolve`).
    """
    speeds = np.asarray(speeds, float)
    if speeds.ndim != 1 or speeds.size < 1 or not np.all(np.isfinite(speeds)):
        raise ValueError("speeds must be a non-empty 1-D array of finite values")
    if np.any(np.diff(speeds) <= 0):
        raise ValueError("speeds must be strictly ascending")
    if n_modes < 1:
        raise ValueError(f"n_modes must be >= 1, got {n_modes}")
    s, m = speeds.size, int(n_modes)
    n_cand = m + max(2, m // 4)
    planar = isinstance(model, LinearRotorModel) and not any(o.endswith(".y") for o in model.outputs)
    fw_kinds = ("forward", "none") if planar else ("forward",)
    with single_thread_blas():
        solve, solver_name = _solver(model, n_basis, n_cand, float(np.median(speeds)), tol)
        rows = [solve(w) for w in speeds]
        tracks = _track(rows, m)
        freq = np.full((s, m), np.nan)
        zeta = np.full((s, m), np.nan)
        err = np.full((s, m), np.nan)
        whirl = np.full((s, m), "none", dtype=object)
        for i, (row, idx) in enumerate(zip(rows, tracks["index"], strict=True)):
            ok = idx >= 0
            lam = row.lam[idx[ok]]
            freq[i, ok] = lam.imag / (2 * np.pi)
            zeta[i, ok] = -lam.real / np.abs(lam)
            err[i, ok] = row.error[idx[ok]]
            whirl[i, ok] = row.whirl[idx[ok]]
        fw, bw = _critical_speeds(solve, speeds, rows, tracks, fw_kinds, max_damping_ratio)
    return CampbellResult(
        speeds, freq, zeta, whirl.astype(str), fw / RPM, bw / RPM, err, tracks["mac"], solver_name
    )


def _solver(model, n_basis, n_cand, basis_speed, tol):
    """``solve(speed) -> _Modes`` (the ``n_cand`` lowest oscillatory modes) and a description."""
    if isinstance(model, LinearRotorModel):
        from fmus.rotor.modal import _linear_xy

        def solve(w):
            lam, vec = sla.eig(model.A(w))
            idx = wanted_indices(lam, n_cand)
            X, Y = _linear_xy(model, vec[:, idx])
            h = whirl_indices(X, Y) if X is not None else np.zeros(idx.size)
            return _candidates(lam[idx], vec[:, idx], h, None, np.zeros(idx.size))

        return solve, "state space (full eig)"
    if not isinstance(model, RotorModel):
        raise TypeError(f"campbell() needs a RotorModel or LinearRotorModel, got {type(model).__name__}")
    ix = np.arange(model.n_nodes) * len(model.dof_names)
    full = n_basis is None
    lms = LowModeSolver(
        model, n_cand, n_basis=None if full else n_basis, basis_speed=basis_speed, tol=tol,
        max_basis=0 if full else None,
    )

    def solve(w):
        res = lms.solve(w)
        idx = wanted_indices(res.eigenvalues, n_cand)
        vec = res.vectors[:, idx]
        return _candidates(
            res.eigenvalues[idx], vec, whirl_indices(vec[ix], vec[ix + 1]), dof_group_shares(model, vec),
            res.error[idx],
        )

    name = "full" if full or lms.full_only else f"ritz (tol {tol:g}, full solve as fallback)"
    return solve, name


def _candidates(lam, vec, h, shares, error) -> _Modes:
    """Candidate modes (already the wanted ones, ascending in frequency) with unit shapes and labels."""
    if shares is None:
        kind = np.array(["lateral"] * lam.size)
    else:
        kind = np.array([MODE_KINDS[j] for j in np.argmax(shares, axis=0)])
        h = np.where(kind == "lateral", h, 0.0)  # axial/torsion modes: no whirl
    whirl = np.array(["forward" if v > WHIRL_TOL else "backward" if v < -WHIRL_TOL else "none" for v in h],
                     dtype=object)
    nrm = np.linalg.norm(vec, axis=0)
    shp = vec / np.where(nrm > 0, nrm, 1.0)
    return _Modes(lam, shp, whirl, kind, np.asarray(error, float))


def mac_matrix(A, B) -> np.ndarray:
    """MAC between the columns of ``A`` (n, a) and ``B`` (n, b); shape (a, b), values in [0, 1]."""
    num = np.abs(A.conj().T @ B) ** 2
    den = np.outer(np.sum(np.abs(A) ** 2, 0), np.sum(np.abs(B) ** 2, 0))
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)


def _track(rows, m):
    """Assign candidates to ``m`` tracks speed by speed by MAC.

    Returns ``index`` (s, m), the candidate of each track at each speed (-1: none), and ``mac`` (s - 1, m),
    the MAC between consecutive speeds (NaN where either end has no mode). A track whose best
    assignment has a MAC below :data:`ASSIGN_MIN` (its mode left the candidate set) takes an unused
    candidate among the ``m`` lowest (a new segment: the MAC to its previous mode is low, so no crossing
    counts across it), or has no mode at that speed.
    """
    s = len(rows)
    index = -np.ones((s, m), int)
    mac = np.full((max(s - 1, 0), m), np.nan)
    k0 = min(m, rows[0].lam.size)
    index[0, :k0] = np.arange(k0)
    last_shape = [rows[0].shapes[:, j] if j < k0 else None for j in range(m)]
    last_lam = [rows[0].lam[j] if j < k0 else None for j in range(m)]
    for i in range(1, s):
        cur = rows[i]
        live = [k for k in range(m) if last_shape[k] is not None]
        if cur.lam.size == 0:
            continue
        if not live:
            k = min(m, cur.lam.size)
            index[i, :k] = np.arange(k)
        else:
            a = np.column_stack([last_shape[k] for k in live])
            la = np.array([last_lam[k] for k in live])
            C = mac_matrix(a, cur.shapes)
            dist = np.abs(la[:, None] - cur.lam[None, :]) / np.abs(la)[:, None]
            r, c = linear_sum_assignment(-(C - 0.1 * np.minimum(dist, 1.0)))
            for rr, cc in zip(r, c, strict=True):
                if C[rr, cc] >= ASSIGN_MIN:
                    index[i, live[rr]] = cc
            # tracks without a match (never started, or their mode left) take the unused low candidates:
            # a new segment, its crossing with the previous one is not counted (continuity below MAC_MIN)
            used = set(index[i][index[i] >= 0].tolist())
            free = [j for j in range(min(cur.lam.size, m)) if j not in used]
            for k in range(m):
                if index[i, k] < 0 and free:
                    index[i, k] = free.pop(0)
        for k in range(m):
            j = index[i, k]
            if j < 0:
                continue
            if index[i - 1, k] >= 0:
                mac[i - 1, k] = mac_matrix(rows[i - 1].shapes[:, [index[i - 1, k]]], cur.shapes[:, [j]])[0, 0]
            last_shape[k], last_lam[k] = cur.shapes[:, j], cur.lam[j]
    return {"index": index, "mac": mac}


def _critical_speeds(solve, speeds, rows, tracks, fw_kinds, max_zeta):
    """Forward and backward 1X crossings [rad/s], refined by root finding on each continuous track."""
    index, mac = tracks["index"], tracks["mac"]
    fw, bw = [], []
    for k in range(index.shape[1]):
        for i in range(speeds.size - 1):
            a_i, b_i = index[i, k], index[i + 1, k]
            if a_i < 0 or b_i < 0 or not mac[i, k] >= MAC_MIN:
                continue
            ga = rows[i].lam[a_i].imag - speeds[i]
            gb = rows[i + 1].lam[b_i].imag - speeds[i + 1]
            if not (ga > 0 >= gb):
                continue
            ends = np.column_stack([rows[i].shapes[:, a_i], rows[i + 1].shapes[:, b_i]])
            root = _refine(solve, speeds[i], speeds[i + 1], ga, gb, ends)
            if root is None:
                continue
            w, mode = root
            if -mode.lam.real / abs(mode.lam) > max_zeta:
                continue
            if mode.whirl in fw_kinds:
                fw.append(w)
            elif mode.whirl == "backward":
                bw.append(w)
    return _unique(fw), _unique(bw)


@dataclass
class _One:
    lam: complex
    whirl: str
    kind: str


def _pick(row: _Modes, ends):
    """The candidate of ``row`` most like the two end shapes of the interval (sum of MACs)."""
    score = mac_matrix(ends, row.shapes).sum(axis=0)
    j = int(np.argmax(score))
    return _One(row.lam[j], str(row.whirl[j]), str(row.kind[j])), float(score[j]) / 2


def _refine(solve, w0, w1, g0, g1, ends):
    """Root of ``Im lambda(Omega) - Omega`` of the mode in ``[w0, w1]`` (Brent); None if lost."""
    if g1 == 0:
        row = solve(w1)
        return w1, _pick(row, ends)[0]
    lost = []

    def g(w):
        one, score = _pick(solve(w), ends)
        if score < MAC_MIN:
            lost.append(w)
        return one.lam.imag - w

    try:
        w = brentq(g, w0, w1, xtol=1e-12 * max(w1, 1.0), rtol=1e-10)
    except ValueError:  # the picked mode does not change sign: not this track's crossing
        return None
    if lost:
        return None
    return w, _pick(solve(w), ends)[0]


def _unique(ws, rtol=1e-7):
    out = []
    for w in sorted(ws):
        if not out or w - out[-1] > rtol * max(w, 1.0):
            out.append(w)
    return np.array(out)
