"""Modes of a rotor at one spin speed: damped natural frequencies, damping ratios and whirl direction.

Works on an assembled FE :class:`~fmus.rotor.assembly.RotorModel` (first-order form of
``M q'' + (C + Omega G) q' + K q = 0``) and on a :class:`~fmus.rotor.linear.LinearRotorModel`
(``eig(A0 + Omega A1)``).

An eigenvalue ``lambda = -zeta w_n + i w_d`` gives frequency ``w_d / (2 pi)`` [Hz] and damping ratio
``zeta = -Re(lambda) / |lambda|``. One mode per eigenvalue with ``Im(lambda) > 0``; the complex conjugates
are dropped. Eigenvalues with ``|lambda|`` below ``1e-7 max|lambda|`` (or 1e-6 rad/s) count as rigid-body
and are reported in ``n_rigid`` (a rigid-body mode is a double zero eigenvalue). Other real eigenvalues
(over-damped) are kept in ``real_eigenvalues``; complex pairs with a damping ratio above
:data:`OVERDAMPED_ZETA` = 0.999 (about to split into two real ones, no oscillation) are not modes either:
they are kept apart in ``overdamped`` (as the Campbell diagram excludes them).

Whirl: with the displacement eigenvector components ``X``, ``Y`` at every node (or output station),
``h = 2 sum Im(X conj(Y)) / sum(|X|^2 + |Y|^2)`` is +1 for circular forward whirl (the orbit turns like
the spin, from ``x`` to ``y``), -1 for circular backward whirl; |h| <= 1e-3 gives "none" (planar motion).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from fmus.rotor._threads import single_thread_blas
from fmus.rotor.assembly import RotorModel
from fmus.rotor.linear import LinearRotorModel

WHIRL_TOL = 1e-3
OVERDAMPED_ZETA = 0.999  # a pair above this is numerically a pair of real eigenvalues about to split
MODE_KINDS = ("lateral", "axial", "torsion")


@dataclass(frozen=True)
class ModalResult:
    """Modes at one speed, sorted by frequency.

    Attributes
    ----------
    speed : float
        Spin speed [rad/s].
    eigenvalues : (m,) complex ndarray
        One per mode (``Im > 0``) [rad/s].
    frequency_hz, damping_ratio : (m,) ndarray
        Damped natural frequency [Hz] and damping ratio [-].
    whirl : tuple of str
        "forward", "backward" or "none" per mode.
    whirl_index : (m,) ndarray
        ``h`` of the module docstring, in [-1, 1].
    kind : tuple of str
        "lateral", "axial" or "torsion": the DOF group holding most of the mode's kinetic-energy norm
        (always "lateral" in 4-DOF models).
    n_rigid : int
        Number of rigid-body (zero-frequency) modes.
    real_eigenvalues : ndarray
        Non-zero real (over-damped) eigenvalues [1/s].
    shapes : (n_dofs, m) complex ndarray or None
        Displacement part of the eigenvectors (FE DOFs or model states).
    overdamped : ndarray
        Eigenvalues (``Im > 0`` member) of the complex pairs with damping ratio > :data:`OVERDAMPED_ZETA`
        [rad/s], ascending in ``|lambda|``; not counted as modes.
    """

    speed: float
    eigenvalues: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    whirl: tuple[str, ...]
    whirl_index: np.ndarray
    kind: tuple[str, ...]
    n_rigid: int
    real_eigenvalues: np.ndarray
    shapes: np.ndarray | None = None
    overdamped: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))

    def to_dict(self) -> dict:
        return {
            "speed_rpm": self.speed * 60 / (2 * np.pi),
            "modes": [
                {
                    "frequency_hz": float(f),
                    "damping_ratio": float(z),
                    "whirl": w,
                    "kind": kd,
                    "eigenvalue_real": float(e.real),
                    "eigenvalue_imag": float(e.imag),
                }
                for f, z, w, kd, e in zip(
                    self.frequency_hz,
                    self.damping_ratio,
                    self.whirl,
                    self.kind,
                    self.eigenvalues,
                    strict=True,
                )
            ],
            "n_rigid_body_modes": self.n_rigid,
            "overdamped_pairs": [
                {"eigenvalue_real": float(e.real), "eigenvalue_imag": float(e.imag),
                 "damping_ratio": float(-e.real / abs(e))}
                for e in self.overdamped
            ],
            "overdamped_rule": f"complex pairs with damping ratio > {OVERDAMPED_ZETA} are not modes",
        }


def first_order_eig(M, D, K, *, vectors=True):
    """Eigen-solution of ``M q'' + D q' + K q = 0`` in first-order form.

    Uses a standard eigenproblem of ``[[0, I], [-M^-1 K, -M^-1 D]]`` when ``M`` is positive definite
    (faster) and the generalized pencil otherwise (massless DOFs give infinite eigenvalues, dropped).

    Returns
    -------
    lam : (k,) complex ndarray
        Finite eigenvalues [rad/s].
    vec : (n, k) complex ndarray or None
        Displacement part of the eigenvectors.
    """
    n = M.shape[0]
    try:
        cho = sla.cho_factor(M)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -sla.cho_solve(cho, K)
        A[n:, n:] = -sla.cho_solve(cho, D)
        out = sla.eig(A, right=vectors, overwrite_a=True, check_finite=False)
    except sla.LinAlgError:
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -D]])
        B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
        out = sla.eig(A, B, right=vectors, check_finite=False)
    lam, vec = (out, None) if not vectors else out
    keep = np.isfinite(lam)
    lam = lam[keep]
    vec = vec[:n, keep] if vectors else None
    return lam, vec


def classify(lam, *, whirl_index=None, shapes=None, shares=None):
    """Build a :class:`ModalResult` from eigenvalues (and optional whirl indices per eigenvalue)."""
    lam = np.asarray(lam, complex)
    scale = max(np.abs(lam).max(initial=0.0), 1.0)
    tol = max(1e-7 * scale, 1e-6)
    zero = np.abs(lam) < tol
    upper = (lam.imag > tol) & ~zero
    over = upper & (-lam.real > OVERDAMPED_ZETA * np.abs(lam))
    osc = upper & ~over
    real = ~zero & (np.abs(lam.imag) <= tol)
    order = np.argsort(lam[osc].imag)
    ev = lam[osc][order]
    h = np.zeros(ev.size) if whirl_index is None else np.asarray(whirl_index)[osc][order]
    if shares is None:
        kind = ("lateral",) * ev.size
    else:
        kind = tuple(MODE_KINDS[j] for j in np.argmax(np.asarray(shares)[:, osc][:, order], axis=0))
        # axial/torsion modes of 6-DOF models: no whirl, whatever tiny lateral content they have
        h = np.where(np.array(kind) == "lateral", h, 0.0)
    whirl = tuple("forward" if v > WHIRL_TOL else "backward" if v < -WHIRL_TOL else "none" for v in h)
    return ModalResult(
        speed=0.0,
        eigenvalues=ev,
        frequency_hz=ev.imag / (2 * np.pi),
        damping_ratio=-ev.real / np.abs(ev),
        whirl=whirl,
        whirl_index=h,
        kind=kind,
        n_rigid=int(zero.sum() // 2),
        real_eigenvalues=np.sort(lam[real].real),
        shapes=None if shapes is None else shapes[:, osc][:, order],
        overdamped=lam[over][np.argsort(np.abs(lam[over]))],
    )


def dof_group_shares(model: RotorModel, vec) -> np.ndarray | None:
    """Shares of each mode's kinetic-energy norm ``v^H M v`` in the lateral, axial and torsion DOFs.

    Returns (3, k) rows [lateral, axial, torsion] summing to 1, or None for a 4-DOF (lateral) model.
    """
    if len(model.dof_names) == 4:
        return None
    nd = len(model.dof_names)
    pos = np.arange(model.n_dofs) % nd
    Mv = model.M @ vec
    e = (vec.conj() * Mv).real  # per-DOF contributions; M has no lateral-axial-torsion coupling
    parts = np.stack([e[pos < 4].sum(0), e[pos == 4].sum(0), e[pos == 5].sum(0)])
    tot = parts.sum(0)
    return np.divide(parts, tot, out=np.tile([[1.0], [0.0], [0.0]], (1, tot.size)), where=tot > 0)


def whirl_indices(X, Y):
    """``h`` per column of the complex displacement components X, Y (shape (k, m)) [-]."""
    num = 2 * np.sum((X * Y.conj()).imag, axis=0)
    den = np.sum(np.abs(X) ** 2 + np.abs(Y) ** 2, axis=0)
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)


def ritz_basis(model: RotorModel, n_basis: int, *, speed: float = 0.0) -> np.ndarray:
    """Lowest ``n_basis`` mass-normalized undamped modes of ``(sym(K(speed)), M)``; shape (n, n_basis)."""
    M, _, _, K = model.matrices(speed)
    Ks = 0.5 * (K + K.T)
    n_basis = min(n_basis, M.shape[0])
    _, phi = sla.eigh(Ks, M, subset_by_index=[0, n_basis - 1], check_finite=False)
    return phi


def modes(model, speed: float = 0.0, *, keep_shapes=False, n_modes: int | None = None) -> ModalResult:
    """Modes of ``model`` at spin speed ``speed`` [rad/s].

    Parameters
    ----------
    model : RotorModel or LinearRotorModel
    speed : float
        Spin speed [rad/s].
    keep_shapes : bool, keyword-only
        Keep the displacement eigenvectors in the result.
    n_modes : int, optional, keyword-only
        Only the lowest ``n_modes`` modes are wanted: an FE model is then solved in a Ritz basis of its
        ``max(60, 4 n_modes)`` lowest undamped modes, enlarged by residual corrections until each wanted
        mode's estimated relative eigenvalue error is below 1e-5, else solved in full
        (:mod:`fmus.rotor.eigensolve`; as the Campbell diagram is). Without it the full first-order
        problem is solved.
    """
    if isinstance(model, LinearRotorModel):
        lam, vec = sla.eig(model.A(speed))
        X, Y = _linear_xy(model, vec)
        h = whirl_indices(X, Y) if X is not None else None
        res = classify(lam, whirl_index=h, shapes=vec if keep_shapes else None)
    elif isinstance(model, RotorModel):
        with single_thread_blas():
            if n_modes is None:
                M, C, G, K = model.matrices(speed)
                lam, vec = first_order_eig(M, C + speed * G, K)
            else:
                from fmus.rotor.eigensolve import LowModeSolver  # noqa: PLC0415 - eigensolve imports this module

                low = LowModeSolver(model, n_modes, basis_speed=speed).solve(speed)
                lam, vec = low.eigenvalues, low.vectors
        ix = np.arange(model.n_nodes) * len(model.dof_names)
        h = whirl_indices(vec[ix], vec[ix + 1])
        res = classify(
            lam, whirl_index=h, shapes=vec if keep_shapes else None, shares=dof_group_shares(model, vec)
        )
    else:
        raise TypeError(f"modes() needs a RotorModel or LinearRotorModel, got {type(model).__name__}")
    if n_modes is not None:
        res = _truncate(res, n_modes)
    return _with_speed(res, speed)


def _truncate(res: ModalResult, n: int) -> ModalResult:
    from dataclasses import replace

    return replace(
        res,
        eigenvalues=res.eigenvalues[:n],
        frequency_hz=res.frequency_hz[:n],
        damping_ratio=res.damping_ratio[:n],
        whirl=res.whirl[:n],
        whirl_index=res.whirl_index[:n],
        kind=res.kind[:n],
        shapes=None if res.shapes is None else res.shapes[:, :n],
    )


def _with_speed(res: ModalResult, speed: float) -> ModalResult:
    from dataclasses import replace

    return replace(res, speed=float(speed))


def _linear_xy(model: LinearRotorModel, vec):
    """Displacement outputs x and y of a state-space model's eigenvectors (None if planar)."""
    stations = [o[:-2] for o in model.outputs if o.endswith(".x")]
    pairs = [
        (model.outputs.index(f"{s}.x"), model.outputs.index(f"{s}.y"))
        for s in stations
        if f"{s}.y" in model.outputs
    ]
    if not pairs:
        return None, None
    ix, iy = np.array(pairs).T
    out = model.C @ vec
    return out[ix], out[iy]
