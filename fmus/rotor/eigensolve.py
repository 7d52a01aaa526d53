"""Lowest modes of a damped gyroscopic FE rotor with a controlled error: residual-enriched Ritz solve.

The quadratic eigenproblem ``(lambda^2 M + lambda D + K) q = 0`` (``D = C + Omega G``) is solved in a
subspace ``V``: first the lowest undamped modes of ``(sym K_ref, M)`` (:func:`fmus.rotor.modal.ritz_basis`).
A damped mode is not in that span when the damping or the cross-coupling is strong (seals, squeeze-film
dampers, heavy AMB damping): its Ritz value can be several percent off. So each wanted Ritz pair
``(lambda_j, q_j)`` is checked by its residual in the full problem, ``r_j = (lambda_j^2 M + lambda_j D + K)
q_j``, and the basis is enlarged by the preconditioned residuals ``P^-1 r_j`` (real and imaginary parts,
``P = sym K_ref + sigma M``, one factorization per model: the out-of-basis part of the first-order mode
correction, a block Davidson step). The Ritz values converge quickly (typically one or two enlargements).

Error estimate (per mode): the relative change ``|lambda' - lambda| / |lambda|`` when the pair is refined in
the 2-D space ``span{q_j, P^-1 r_j}`` (one Davidson step of that mode alone): first order in the residual,
it estimates the error of ``lambda_j`` (checked against the full solve in the tests). The solve stops when
every wanted mode's estimate is below ``tol``; the relative error of the frequency ``Im lambda`` is then
about ``tol / sqrt(1 - zeta^2)`` and the error of the damping ratio about ``tol``. With the default
``tol = 1e-5`` the documented 0.1 % frequency accuracy holds with a wide margin (on ROSS's compressor
example, seals with damping ratios to 0.35: true errors below 1e-5, tests/rotor/test_campbell.py). If the
basis would exceed ``max_basis`` vectors or the estimate does not settle in ``max_iter`` enlargements, the
full first-order problem is solved instead (``method = "full"``).

Also reported: the normwise backward error ``eta_j = ||r_j|| / ((|lambda|^2 ||M|| + |lambda| ||D|| +
||K||) ||q_j||)`` (Tisseur 2000; Frobenius norms), i.e. the relative size of the smallest perturbation of the
matrices for which the pair is exact.

Limitation (shared by every subspace method): a mode with no component at all in the undamped basis and its
enlargements is not found. The basis holds at least ``4 n_wanted`` (60 by default) undamped modes.

Speed-to-speed warm start: :class:`LowModeSolver` starts each solve from ``phi`` plus the previous solve's
enlargement, so results depend on the previous speed at the level of ``tol`` only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla
from scipy import sparse
from scipy.sparse.linalg import splu

from fmus.rotor.assembly import RotorModel
from fmus.rotor.modal import OVERDAMPED_ZETA, first_order_eig, ritz_basis

DEFAULT_TOL = 1e-5


@dataclass(frozen=True)
class LowModes:
    """Result of :func:`solve_low_modes` at one speed.

    Attributes
    ----------
    eigenvalues : (k,) complex ndarray
        All finite eigenvalues of the final reduced (or full) problem [rad/s].
    vectors : (n, k) complex ndarray
        Their displacement eigenvectors in the full DOFs.
    error : (k,) ndarray
        Relative eigenvalue error estimate per eigenvalue [-]; ``inf`` for eigenvalues that were not
        wanted (not checked), 0 for the full solve.
    backward_error : (k,) ndarray
        Normwise backward error of each pair in the full problem [-] (NaN if not computed).
    method : str
        "ritz" or "full".
    n_basis : int
        Final basis size (the number of DOFs for "full").
    """

    eigenvalues: np.ndarray
    vectors: np.ndarray
    error: np.ndarray
    backward_error: np.ndarray
    method: str
    n_basis: int



def wanted_indices(lam, n_wanted: int) -> np.ndarray:
    """Indices of the ``n_wanted`` lowest-frequency oscillatory eigenvalues, ascending in frequency.

    Not wanted: rigid-body (zero) eigenvalues, real (over-damped) ones, and pairs with a damping ratio above
    :data:`OVERDAMPED_ZETA`: numerically indistinguishable from a pair of real eigenvalues about to split
    (``Im lambda < 0.045 |lambda|``), no oscillation.
    """
    lam = np.asarray(lam, complex)
    scale = max(np.abs(lam).max(initial=0.0), 1.0)
    tol = max(1e-7 * scale, 1e-6)
    zeta = -lam.real / np.where(lam != 0, np.abs(lam), 1.0)
    osc = np.flatnonzero((lam.imag > tol) & (np.abs(lam) >= tol) & (zeta <= OVERDAMPED_ZETA))
    return osc[np.argsort(lam[osc].imag)][:n_wanted]


class LowModeSolver:
    """Reusable solver for one model: the undamped basis and the preconditioner are built once.

    Parameters
    ----------
    model : RotorModel
    n_wanted : int
        Number of lowest oscillatory modes whose accuracy is controlled.
    n_basis : int or None
        Initial basis size (default ``max(60, 4 n_wanted)``); ``None`` with ``full=True`` semantics are
        handled by the caller.
    basis_speed : float
        Speed [rad/s] at which the undamped basis and the preconditioner are built.
    tol : float
        Relative eigenvalue error target of every wanted mode.
    max_basis : int or None
        Largest basis before falling back to the full solve (default ``n_dofs // 2``).
    max_iter : int
        Largest number of enlargements.
    """

    def __init__(self, model: RotorModel, n_wanted: int, *, n_basis=None, basis_speed=0.0,
                 tol=DEFAULT_TOL, max_basis=None, max_iter=6):
        self.model = model
        self.n_wanted = int(n_wanted)
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        n = model.n_dofs
        self.max_basis = int(max_basis) if max_basis is not None else n // 2
        nb = min(n_basis or max(60, 4 * self.n_wanted), n)
        # magnetic-bearing controller states are massless coordinates: no undamped basis of (K, M)
        self.full_only = 2 * nb >= n or self.max_basis <= 0 or model.n_controller_states > 0
        self._extra = None
        if self.full_only:
            return
        self.phi = ritz_basis(model, nb, speed=basis_speed)
        M, _, _, K = model.matrices(basis_speed)
        Ks = 0.5 * (K + K.T)
        # sigma: the lowest non-zero undamped eigenvalue of the basis; makes P positive definite even
        # for a free-free rotor (K singular) while keeping it close to K for the out-of-basis modes.
        w2 = np.diag(self.phi.T @ Ks @ self.phi)
        pos = w2[w2 > 1e-8 * max(w2.max(), 1.0)]
        sigma = float(pos.min()) if pos.size else 1.0
        # FE matrices are banded: sparse storage makes the products with the basis O(n) instead of O(n^2)
        self._P = splu(sparse.csc_matrix(Ks + sigma * M))
        self._M = sparse.csr_matrix(model.M)
        self._G = sparse.csr_matrix(model.G)
        self._CK = None if model.speed_dependent else (sparse.csr_matrix(model.C0), sparse.csr_matrix(model.K0))
        self._extra = None

    def solve(self, speed: float) -> LowModes:
        """Eigen-solution at spin speed ``speed`` [rad/s] with every wanted mode's estimate below ``tol``."""
        model = self.model
        if self.full_only:
            M, C, G, K = model.matrices(speed)
            return self._full(M, C + speed * G, K)
        if self._CK is None:
            _, C, _, K = model.matrices(speed)
            C, K = sparse.csr_matrix(C), sparse.csr_matrix(K)
        else:
            C, K = self._CK
        M = self._M
        D = C + speed * self._G
        norms = (spla.norm(M), spla.norm(D), spla.norm(K))
        # warm start: the enlargement of the previous solve (orthonormal to phi, so V stays M-orthonormal)
        V = self.phi if self._extra is None else np.hstack([self.phi, self._extra])
        for _ in range(self.max_iter + 1):
            # V is M-orthonormal: the reduced mass matrix is the identity
            lam, y = first_order_eig(np.eye(V.shape[1]), V.T @ (D @ V), V.T @ (K @ V))
            q = V @ y
            want = wanted_indices(lam, self.n_wanted)
            R, MDKq = _residuals(M, D, K, lam[want], q[:, want])
            eta = np.full(lam.size, np.nan)
            eta[want] = _backward_error(R, lam[want], q[:, want], norms)
            T = self._P.solve(np.ascontiguousarray(R.real)) + 1j * self._P.solve(np.ascontiguousarray(R.imag))
            T = T - V @ ((M @ V).T @ T)  # out-of-basis part of the correction
            err = np.full(lam.size, np.inf)
            err[want] = _local_change(M, D, K, lam[want], q[:, want], T, MDKq) / np.abs(lam[want])
            bad = ~(err[want] < self.tol)
            if not bad.any():
                return LowModes(lam, q, err, eta, "ritz", V.shape[1])
            # enlarge by the corrections of the unconverged modes (real and imaginary parts)
            T = _m_orthonormal_complement(np.hstack([T[:, bad].real, T[:, bad].imag]), V, M)
            if T.shape[1] == 0 or V.shape[1] + T.shape[1] > self.max_basis:
                break
            V = np.hstack([V, T])
            self._extra = V[:, self.phi.shape[1]:]
        self._extra = None
        M, C, G, K = model.matrices(speed)
        return self._full(M, C + speed * G, K)

    @staticmethod
    def _full(M, D, K) -> LowModes:
        lam, vec = first_order_eig(M, D, K)
        return LowModes(lam, vec, np.zeros(lam.size), np.zeros(lam.size), "full", M.shape[0])


def _residuals(M, D, K, lam, q):
    """``(lambda^2 M + lambda D + K) q`` per column, (n, k) complex, and ``(M q, D q, K q)``."""
    Mq, Dq, Kq = M @ q, D @ q, K @ q
    return Mq * lam**2 + Dq * lam + Kq, (Mq, Dq, Kq)


def _local_change(M, D, K, lam, q, T, MDKq):
    """|Change| of each eigenvalue when its pair is refined in the 2-D space ``span{q_j, t_j}`` [rad/s].

    ``t_j`` is the (out-of-basis) preconditioned residual: one Davidson step per mode. The change
    estimates the error of ``lambda_j`` (first order in the residual). The 2 x 2 quadratic eigenproblem
    is solved as the roots of its quartic determinant.
    """
    nq = np.linalg.norm(q, axis=0)
    nt = np.linalg.norm(T, axis=0)
    ok = nt > 1e-14 * nq
    Q = q / np.where(nq > 0, nq, 1.0)
    Tn = T / np.where(ok, nt, 1.0)
    blocks = []
    for A, Aq in zip((M, D, K), MDKq, strict=True):
        Aq = Aq / np.where(nq > 0, nq, 1.0)
        At = A @ Tn
        blocks.append((
            np.sum(Q.conj() * Aq, 0), np.sum(Q.conj() * At, 0),
            np.sum(Tn.conj() * Aq, 0), np.sum(Tn.conj() * At, 0),
        ))
    (m11, m12, m21, m22), (d11, d12, d21, d22), (k11, k12, k21, k22) = blocks

    def mul(a, b):  # product of two quadratics (descending coefficients), per mode
        return np.stack([a[0] * b[0], a[0] * b[1] + a[1] * b[0], a[0] * b[2] + a[1] * b[1] + a[2] * b[0],
                         a[1] * b[2] + a[2] * b[1], a[2] * b[2]])

    det = mul((m11, d11, k11), (m22, d22, k22)) - mul((m12, d12, k12), (m21, d21, k21))
    out = np.zeros(lam.size)
    for j in np.flatnonzero(ok):
        c = det[:, j]
        scale = np.abs(c).max()
        mu = np.roots(c / scale) if scale > 0 else np.zeros(0)
        out[j] = np.abs(mu - lam[j]).min() if mu.size else np.inf
    return out


def _backward_error(R, lam, q, norms):
    a = np.abs(lam)
    den = (a**2 * norms[0] + a * norms[1] + norms[2]) * np.linalg.norm(q, axis=0)
    return np.linalg.norm(R, axis=0) / np.where(den > 0, den, 1.0)


def _m_orthonormal_complement(T, V, M):
    """Columns of ``T`` made M-orthonormal to ``V`` (M-orthonormal) and to each other; tiny ones dropped."""
    MV = M @ V
    for _ in range(2):  # classical Gram-Schmidt twice is as good as modified for this purpose
        T = T - V @ (MV.T @ T)
    G = T.T @ (M @ T)
    w, U = np.linalg.eigh(0.5 * (G + G.T))
    keep = w > 1e-12 * max(w.max(initial=0.0), 1e-300)
    T = T @ (U[:, keep] / np.sqrt(w[keep]))
    # one more pass against V after the rotation, for round-off
    T = T - V @ (MV.T @ T)
    return T
