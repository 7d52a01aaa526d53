"""State-space approximation of the radiation retardation kernel of Cummins' equation.

The memory term ``mu(t) = int_0^t K(t - tau) xi'(tau) dtau`` has the transfer function (Ogilvie's relation,
time factor ``exp(+j w t)`` as in control theory)::

    K(jw) = B(w) + j w (A(w) - A_inf)

which is identified per DOF pair (i, j) by a rational function of relative degree one with a zero at the
origin (K(0) = 0 and K(jw) -> 0 as w -> inf follow from the physics)::

    K_ij(s) ~= P(s) / Q(s),   P = p_{n-1} s^{n-1} + ... + p_1 s,   Q = s^n + q_{n-1} s^{n-1} + ... + q_0

The fit is written here by hand with numpy/scipy (frequency-domain identification after Perez & Fossen,
2009): a linearised least-squares fit ``P - K Q ~= 0`` (Levy) refined by Sanathanan-Koerner iterations,
unstable poles reflected into the left half plane, then the numerator refitted with the denominator
fixed. The order is the lowest in ``orders`` reaching the requested error. Frequencies are scaled by
``w_s`` for conditioning. Realisation: controllable canonical form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag


@dataclass(frozen=True)
class KernelFit:
    """Rational fit of one retardation kernel entry.

    Attributes
    ----------
    i, j : int
        Influenced and radiating DOF.
    A, B, C : ndarray
        Realisation ``x' = A x + B xi'_j``, ``mu_i = C x`` (shapes (n, n), (n,), (n,)).
    order : int
    relative_error : float
        ``max_w |K_fit - K| / max_w |K|`` over the fitted frequencies.
    """

    i: int
    j: int
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    order: int
    relative_error: float

    def response(self, omega) -> np.ndarray:
        """K_fit(jw) at ``omega`` [rad/s] (complex, shape of omega)."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        n = self.A.shape[0]
        out = np.array([self.C @ np.linalg.solve(1j * wk * np.eye(n) - self.A, self.B) for wk in w])
        return out.reshape(np.shape(omega))


def kernel_frequency_response(omega, added_mass, damping, added_mass_inf) -> np.ndarray:
    """K(jw) = B(w) + j w (A(w) - A_inf), shape (n_w, 6, 6) complex."""
    w = np.asarray(omega, dtype=float)[:, None, None]
    return damping + 1j * w * (added_mass - added_mass_inf[None])


def _fit_once(s, k, n, weights):
    """Weighted linear LS for P (n-1 coeffs, no constant) and Q (monic, n coeffs); s scaled."""
    cols = [s**m for m in range(1, n)] + [-k * s**m for m in range(n)]
    a = np.column_stack(cols) * weights[:, None]
    rhs = k * s**n * weights
    a_ri = np.vstack([a.real, a.imag])
    r_ri = np.concatenate([rhs.real, rhs.imag])
    sol = np.linalg.lstsq(a_ri, r_ri, rcond=None)[0]
    p = np.concatenate([[0.0], sol[: n - 1]])        # p_0 = 0 (zero at the origin)
    q = np.concatenate([sol[n - 1:], [1.0]])          # q_0 .. q_{n-1}, 1
    return p, q


def _refit_numerator(s, k, q):
    n = q.size - 1
    qs = np.polyval(q[::-1], s)
    cols = np.column_stack([s**m / qs for m in range(1, n)])
    a = np.vstack([cols.real, cols.imag])
    r = np.concatenate([k.real, k.imag])
    sol = np.linalg.lstsq(a, r, rcond=None)[0]
    return np.concatenate([[0.0], sol])


def _stabilise(q):
    roots = np.roots(q[::-1])
    roots = np.where(roots.real > 0, -roots.real + 1j * roots.imag, roots)
    roots = np.where(np.abs(roots.real) < 1e-6, roots - 1e-3, roots)  # keep poles off the axis
    return np.real(np.poly(roots))[::-1]


def _canonical(p, q, w_s, scale):
    """Controllable canonical realisation of scale * P(s/w_s) / Q(s/w_s)."""
    n = q.size - 1
    a = np.zeros((n, n))
    a[:-1, 1:] = np.eye(n - 1)
    a[-1, :] = -q[:-1]
    b = np.zeros(n)
    b[-1] = 1.0
    c = scale * p[:n]
    return w_s * a, w_s * b, c


def fit_kernel(omega, k, *, orders=(2, 3, 4, 5, 6, 7, 8), tolerance=0.03, iterations=8,
               i: int = 0, j: int = 0, n_data: int | None = None) -> KernelFit:
    """Fit one kernel entry ``k`` (n_w,) complex sampled at ``omega`` (n_w,) [rad/s].

    The error is measured on the first ``n_data`` samples (default all). Returns the fit of lowest order
    whose relative error is below ``tolerance``, or the best one.
    """
    w = np.asarray(omega, dtype=float)
    k = np.asarray(k, dtype=complex)
    n_data = w.size if n_data is None else n_data
    scale = float(np.max(np.abs(k))) or 1.0
    kn = k / scale
    w_s = float(np.sqrt(w[0] * w[n_data - 1]))
    s = 1j * w / w_s
    best = None
    for n in orders:
        weights = np.ones(w.size)
        for _ in range(iterations):
            p, q = _fit_once(s, kn, n, weights)
            weights = 1.0 / np.maximum(np.abs(np.polyval(q[::-1], s)), 1e-12)
        q = _stabilise(q)
        p = _refit_numerator(s, kn, q)
        resid = np.polyval(p[::-1], s) / np.polyval(q[::-1], s) - kn
        err = float(np.max(np.abs(resid[:n_data])))
        a, b, c = _canonical(p, q, w_s, scale)
        fit = KernelFit(i, j, a, b, c, n, err)
        if best is None or err < best.relative_error:
            best = fit
        if err < tolerance:
            return fit
    return best


@dataclass(frozen=True)
class RadiationStateSpace:
    """All kernel fits assembled: ``x_r' = A x_r + B xi'``, ``mu = C x_r`` (B (n, 6), C (6, n))."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    fits: tuple[KernelFit, ...]

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def response(self, omega) -> np.ndarray:
        """K_fit(jw) (n_w, 6, 6) complex."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        out = np.zeros((w.size, 6, 6), dtype=complex)
        for f in self.fits:
            out[:, f.i, f.j] = f.response(w)
        return out


def fit_radiation(omega, added_mass, damping, added_mass_inf, *, tolerance=0.03,
                  threshold=1e-3) -> RadiationStateSpace:
    """Fit every significant entry of K(jw) and stack the realisations.

    An entry (i, j) is kept when ``max|K_ij| > threshold sqrt(max|K_ii| max|K_jj|)``; the others (zero by
    the hull's symmetries, or negligible) are left out.
    """
    n_data = np.asarray(omega).size
    kk = kernel_frequency_response(omega, added_mass, damping, added_mass_inf)
    peak = np.max(np.abs(kk[:n_data]), axis=0)
    diag = np.diag(peak)
    fits = []
    for i in range(6):
        for j in range(6):
            ref = np.sqrt(diag[i] * diag[j])
            if peak[i, j] > 0 and peak[i, j] > threshold * ref:
                fits.append(fit_kernel(omega, kk[:, i, j], tolerance=tolerance, i=i, j=j, n_data=n_data))
    if not fits:
        return RadiationStateSpace(np.zeros((0, 0)), np.zeros((0, 6)), np.zeros((6, 0)), ())
    a = block_diag(*[f.A for f in fits])
    n = a.shape[0]
    b = np.zeros((n, 6))
    c = np.zeros((6, n))
    k0 = 0
    for f in fits:
        b[k0:k0 + f.order, f.j] = f.B
        c[f.i, k0:k0 + f.order] = f.C
        k0 += f.order
    return RadiationStateSpace(a, b, c, tuple(fits))
