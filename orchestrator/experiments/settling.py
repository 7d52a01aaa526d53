"""How long a sine-excited loop needs to settle, from the loop's own dynamics.

A stepped-sine run starts the sine at ``t = 0`` from rest. For the linear discrete loop
``x_{k+1} = A x_k + B u_k``, ``y_k = C x_k + D u_k`` (the analytic model of the co-simulation at its step
``h``) driven by ``u_k = sin(w k)`` (``w = 2 pi f h``), the state is the periodic steady state
``x_ss,k = Im(X e^{j w k})``, ``X = (e^{j w} I - A)^{-1} b``, plus the transient ``A^k e`` with
``e = x_0 - x_ss,0 = -Im(X)``. Every pole takes part, excited by the onset of the sine and decaying at its
own rate: a lightly damped pole sets a long settle time (most of all next to its frequency), a well damped
loop a short one.

What a run measures is the harmonic fitted over a window of ``W`` samples. The transient's share of the
harmonic fitted over the window that starts at sample ``s`` is exactly
``Y_tr(s) = (2/W) e^{-j w s} C A^s p`` with ``p = sum_{m<W} (e^{-j w} A)^m e`` (an integer number of
periods: the least-squares fit is the discrete Fourier projection; its linear-trend term only removes more of
a slow transient, so this is on the safe side). After ``S`` settle samples the run's estimate is off by
``|Y_tr(S + W)|`` and the two windows differ by ``|Y_tr(S + W) - Y_tr(S)|``; the run's check also wants
the non-harmonic rest of the last window small, bounded by the transient ``|C A^k e|`` itself at 8
instants of that window. The settle length is the smallest ``S`` (to 1.5 %) at which all are below
``fraction`` of the steady response ``|C X + d|``.

How ``A^S`` is applied (:class:`LoopDecomposition`, once per loop, shared by its inputs and frequencies):
the balanced ``A`` is brought to complex Schur form ``A = Z T Z^H`` with the slow eigenvalues
(``|z| >= 1/2``) first. A sampled loop's delay lines make ``A`` defective (Jordan blocks at ``z = 0``), which
no eigenvector basis represents; but they and every other fast pole are gone after a few samples:
``A^k`` for ``k >= s0`` (the smallest power of two at which the fast block of ``T^k`` is below 1e-14 of
``T^k``) maps every state into the slow invariant subspace, where the eigenvectors ``V`` of the slow block
are a basis: ``A^k x = Z_1 V diag(lambda^(k - s0)) V^-1 [T^s0]_slow Z^H x``. The harmonic fit of any
``S >= s0`` then costs a product with a diagonal instead of ``log2 S`` dense products, and
``(e^{jw} I - A)^{-1}`` a triangular solve. Lengths below ``s0`` use exact binary powers of ``A``, as does a
loop whose slow eigenvectors are ill-conditioned (condition number above 1e9: a defective slow pole).

A periodic run (multisine) is the same problem with a periodic input: :func:`settle_periods` starts from the
state of the periodic steady state at a period's start and asks for the transient's share of the analysed
periods' DFT at the excited bins.

Hand-written (no library computes it): scipy/python-control give poles and steady-state responses, not the
settle time of a windowed harmonic fit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from fmus.rotor._threads import single_thread_blas

__all__ = ["LoopDecomposition", "TransientModel", "transient_model", "settle_samples", "settle_periods"]

#: |z| from which a pole counts as slow (kept in the modal form); faster poles are gone after s0 samples.
_SLOW = 0.5
#: Size of the fast block of T^s0, relative to T^s0, at which the fast part counts as gone.
_FAST_GONE = 1e-14
#: Longest s0 searched for [samples]; beyond it the loop is handled by binary powers only.
_MAX_S0 = 4096
#: Condition number of the slow eigenvectors above which the modal form is not trusted.
_MAX_COND = 1e9


@dataclass(eq=False)
class LoopDecomposition:
    """The discrete loop matrix ``A`` prepared for ``A^s v`` and ``(zeta I - A)^-1 v``; see the module doc.

    Works in balanced coordinates ``x_b = x / scale`` (a diagonal similarity, exact in floating point), as
    a loop mixing metres, volts and amperes has entries over 18 orders of magnitude.

    Attributes
    ----------
    A : (n, n) ndarray
        The loop matrix as given.
    scale : (n,) ndarray
        Balancing: ``A_b = diag(1/scale) A diag(scale)``.
    Z, T : (n, n) complex ndarray
        Schur form of ``A_b`` (slow eigenvalues first).
    n_slow : int
    s0 : int or None
        Samples after which the fast part is gone; None: no modal form (binary powers only).
    lam : (n_slow,) complex ndarray
        Slow eigenvalues.
    ZV : (n, n_slow) complex ndarray
        ``Z_1 V``: slow eigenvectors in balanced coordinates.
    M0 : (n_slow, n) complex ndarray
        ``V^-1 [T^s0]_slow Z^H``: modal coordinates of ``A_b^s0 x_b``.
    spectral_radius : float
    """

    A: np.ndarray
    scale: np.ndarray
    Ab: np.ndarray
    Z: np.ndarray
    T: np.ndarray
    n_slow: int
    s0: int | None
    lam: np.ndarray | None
    ZV: np.ndarray | None
    M0: np.ndarray | None
    spectral_radius: float
    powers: list = field(default_factory=list, repr=False)

    def __post_init__(self):
        self.ZH = np.ascontiguousarray(self.Z.conj().T)
        self.log_lam = None if self.lam is None else np.log(self.lam.astype(complex))

    @classmethod
    def of(cls, A) -> LoopDecomposition:
        """Decompose ``A`` (n, n)."""
        A = np.asarray(A, float)
        with single_thread_blas():  # small dense matrices: BLAS threads only wait for each other
            Ab, (scale, _) = linalg.matrix_balance(A, permute=False, separate=True)
            T, Z, n_slow = linalg.schur(Ab, output="complex", sort=lambda z: abs(z) >= _SLOW)
            rho = float(np.max(np.abs(np.diag(T)), initial=0.0))
            s0, lam, ZV, M0 = cls._modal(T, Z, n_slow)
        return cls(A, scale, Ab, Z, T, n_slow, s0, lam, ZV, M0, rho, [Ab])

    @staticmethod
    def _modal(T, Z, ns):
        n = T.shape[0]
        if ns == 0:
            return None, None, None, None
        P, s0 = np.eye(n, dtype=complex), 0
        while np.linalg.norm(P[ns:, ns:]) > _FAST_GONE * np.linalg.norm(P[:ns]):
            if s0 >= _MAX_S0:
                return None, None, None, None
            P, s0 = (T.copy(), 1) if s0 == 0 else (P @ P, 2 * s0)
        lam, V = np.linalg.eig(T[:ns, :ns])
        if not np.all(np.isfinite(V)) or np.linalg.cond(V) > _MAX_COND:
            return None, None, None, None
        M0 = np.linalg.solve(V, P[:ns] @ Z.conj().T)
        return s0, lam, Z[:, :ns] @ V, M0

    def power(self, j: int) -> np.ndarray:
        """``A_b^(2^j)``."""
        while j >= len(self.powers):
            self.powers.append(self.powers[-1] @ self.powers[-1])
        return self.powers[j]

    def apply_power(self, s: int, v: np.ndarray) -> np.ndarray:
        """``A_b^s v`` for an integer ``s >= 0`` (balanced coordinates), ``v`` (n,) or (n, k)."""
        if self.s0 is not None and s >= self.s0:
            lam = self.lam ** (s - self.s0)
            return self.ZV @ ((lam if v.ndim == 1 else lam[:, None]) * (self.M0 @ v))
        j = 0
        while s:
            if s & 1:
                v = self.power(j) @ v
            s >>= 1
            j += 1
        return v

    def apply_powers(self, s: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``[A_b^s_0 v, A_b^s_1 v, ...]`` (n, len(s)) for one vector ``v`` (n,)."""
        if self.s0 is not None and np.min(s) >= self.s0:
            return self.ZV @ (self.lam[:, None] ** (np.asarray(s) - self.s0) * (self.M0 @ v)[:, None])
        return np.column_stack([self.apply_power(int(k), v) for k in s])

    def solve_shifted_many(self, zetas: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``[(zeta_0 I - A_b)^-1 v, (zeta_1 I - A_b)^-1 v, ...]`` (n, K): one back substitution for all."""
        zetas = np.asarray(zetas, complex)
        w = self.ZH @ v
        T = self.T
        n = T.shape[0]
        y = np.zeros((n, zetas.size), complex)
        for i in range(n - 1, -1, -1):
            y[i] = (w[i] + T[i, i + 1:] @ y[i + 1:]) / (zetas - T[i, i])
        return self.Z @ y

    def solve_shifted(self, zeta: complex, v: np.ndarray) -> np.ndarray:
        """``(zeta I - A_b)^-1 v`` (balanced coordinates) by a triangular solve in the Schur basis."""
        shifted = -self.T
        shifted.flat[:: shifted.shape[0] + 1] += zeta
        return self.Z @ linalg.solve_triangular(shifted, self.ZH @ v, check_finite=False)


@dataclass(frozen=True, eq=False)
class TransientModel:
    """A discrete loop for one excited input, in the balanced coordinates of its :class:`LoopDecomposition`.

    Attributes
    ----------
    loop : LoopDecomposition
        Shared between the inputs of one loop.
    b : (n,) ndarray
        The excited input's column of ``B`` (balanced).
    C : (m, n) ndarray
        The measured outputs' rows (balanced).
    d : (m,) ndarray
    """

    loop: LoopDecomposition
    b: np.ndarray
    C: np.ndarray
    d: np.ndarray

    @property
    def A(self) -> np.ndarray:
        return self.loop.A

    @property
    def spectral_radius(self) -> float:
        return self.loop.spectral_radius

    def apply_power(self, s: int, v: np.ndarray) -> np.ndarray:
        """``A^s v`` in the model's (balanced) coordinates."""
        return self.loop.apply_power(s, v)

    def settled(self, vectors: np.ndarray, target: float):
        """``g(S) -> bool``: whether ``max_k |C A^S v_k| <= target`` for the columns ``v_k`` of ``vectors``."""
        loop = self.loop
        if loop.s0 is not None:
            G = self.C @ loop.ZV
            modal = loop.M0 @ vectors

        def g(s: int) -> bool:
            if loop.s0 is not None and s >= loop.s0:
                y = G @ (np.exp((s - loop.s0) * loop.log_lam)[:, None] * modal)
            else:
                y = self.C @ loop.apply_power(s, vectors)
            return float(np.linalg.norm(y, axis=0).max()) <= target

        return g


def transient_model(A, B, C, D, input_index: int, output_indices, *, like: TransientModel | None = None
                    ) -> TransientModel:
    """The loop ``(A, B, C, D)`` (discrete) seen from input ``input_index`` at the given outputs.

    ``like``: a model of the same ``A`` (another input) whose decomposition is reused.
    """
    A = np.asarray(A, float)
    if like is not None and (like.A is A or np.array_equal(like.A, A)):
        loop = like.loop
    else:
        loop = LoopDecomposition.of(A)
    idx = list(output_indices)
    return TransientModel(loop, np.asarray(B, float)[:, input_index] / loop.scale,
                          np.asarray(C, float)[idx] * loop.scale, np.asarray(D, float)[idx, input_index])


def settle_samples(model: TransientModel, frequency_hz: float, step_size: float, *, window: int,
                   fraction: float, max_samples: int) -> int | None:
    """Smallest number of settle samples after which the transient's effect is below ``fraction``.

    Parameters
    ----------
    model : TransientModel
    frequency_hz : float
        Excitation frequency [Hz].
    step_size : float
        The loop's step [s].
    window : int
        Samples of one measurement window.
    fraction : float
        Allowed error and change of the fitted harmonic, relative to the steady response.
    max_samples : int
        Upper bound of the search.

    Returns
    -------
    int or None
        The settle length in samples, at most ``max_samples``; None if the loop is unstable (no settle
        time helps: the run itself reports it).
    """
    if model.spectral_radius >= 1.0:
        return None
    w = 2.0 * np.pi * frequency_hz * step_size
    jw = np.exp(1j * w)
    X = model.loop.solve_shifted(jw, model.b)
    target = fraction * np.linalg.norm(model.C @ X + model.d) * window / 2.0
    if target == 0.0:
        return 0
    e = -X.imag
    # p = sum_{m<W} (e^{-jw} A)^m e = (I - e^{-jwW} A^W)(I - e^{-jw} A)^{-1} e, and
    # I - e^{-jw} A = e^{-jw} (e^{jw} I - A): the same shifted solve.
    z = jw * model.loop.solve_shifted(jw, e)
    rot = np.exp(-1j * w * window)
    Az, Ae = model.apply_power(window, np.column_stack([z, e])).T
    p = z - rot * Az
    q2 = rot * (Az - rot * model.apply_power(window, Az))  # = e^{-jwW} A^W p: window 2 against window 1
    # The run's check also wants the non-harmonic rest of the last window small: the transient itself at
    # 8 instants of that window bounds it (its peak over the window, not only its harmonic share).
    rest = model.loop.apply_powers(window + (window // 8) * np.arange(8), e)
    vectors = np.column_stack([q2, q2 - p, rest * (window / 2.0)])
    settled = model.settled(vectors, target)
    # Double to a settled length, then bisect below it, to 1.5 %. A length the modal form covers that is
    # not settled spares the exact (binary-power) checks of the shorter ones.
    s0 = model.loop.s0
    if s0 and not settled(s0):
        lo, hi = s0, 2 * s0
    elif settled(0):
        return 0
    else:
        lo, hi = 0, 1
    return _first_settled(settled, lo, hi, max_samples, lambda hi: max(1, hi // 64))  # 1.5 % is close enough


def _first_settled(settled, lo: int, hi: int, limit: int, resolution=lambda hi: 1) -> int:
    """The shortest length that ``settled`` accepts, found by doubling ``hi`` (from the bracket
    ``lo`` not settled, ``hi`` to test) up to ``limit`` and bisecting down to ``resolution(hi)``."""
    while not settled(hi):
        if hi >= limit:
            return limit
        lo, hi = hi, min(2 * hi, limit)
    while hi - lo > resolution(hi):
        mid = (lo + hi) // 2
        if settled(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _steady_period_state(u_period: np.ndarray, solved: dict) -> np.ndarray:
    """State at the start of a period of the periodic steady state under ``u_period`` (balanced).

    ``x_ss,0 = (1/N) sum_k (e^{j theta_k} I - A)^{-1} b U_k`` over the DFT bins ``U_k`` of one period
    (exact for any periodic input: the DFT represents it exactly); real, so bins ``0 < k < N/2`` count
    twice. ``solved[k]``: ``(e^{j theta_k} I - A)^{-1} b`` for every bin where ``U_k != 0``.
    """
    N = u_period.size
    U = np.fft.rfft(u_period)
    x0 = 0.0
    for k in _nonzero_bins(U):
        weight = 1.0 if k == 0 or 2 * k == N else 2.0
        x0 = x0 + weight * np.real(solved[k] * U[k]) / N
    return x0


def _nonzero_bins(U: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.abs(U) > 1e-13 * np.abs(U).max(initial=0.0))


def settle_periods(model: TransientModel, u_period: np.ndarray, bins: np.ndarray, *, periods: int,
                   fraction: float, max_periods: int) -> int | None:
    """Smallest number of settle periods after which a periodic run's analysis sees no transient.

    The run starts from rest under the periodic input ``u_period`` (N samples, repeated); the transient is
    ``A^k e`` with ``e = -x_ss,0`` (:func:`_steady_period_state`). Its DFT over the period starting at
    sample ``s``, at bin ``k``, is ``C A^s (I - A^N)(I - e^{-j theta_k} A)^{-1} e`` (a geometric sum over
    the period, ``theta_k = 2 pi k / N``). After ``P`` settle periods, with ``periods`` periods analysed,
    three things must be below ``fraction``:

    * at every bin, the mean over the analysed periods (what the H1 estimate on one-period segments adds
      to ``Y_k``), relative to the steady ``|Y_k|`` (norm over the outputs);
    * the change from the first to the last analysed period over all bins (the run's periodicity check),
      relative to the steady response over all bins;
    * the change of the mean level (bin 0) between them (the run's drift check), relative to the steady
      rms of the outputs.

    Parameters
    ----------
    model : TransientModel
    u_period : (N,) ndarray
        One period of the excitation at the model's input.
    bins : (K,) ndarray of int
        The analysed bins (``0 < k < N/2``).
    periods : int
        Periods analysed after the settle periods.
    fraction : float
        Allowed relative error / change.
    max_periods : int
        Upper bound of the search.

    Returns
    -------
    int or None
        Settle periods, at most ``max_periods``; None for an unstable loop.
    """
    if model.spectral_radius >= 1.0:
        return None
    loop = model.loop
    u_period = np.asarray(u_period, float)
    N = u_period.size
    U = np.fft.rfft(u_period)
    bins = np.asarray(bins, int)
    jth = np.exp(2j * np.pi * bins / N)
    needed = np.union1d(bins, _nonzero_bins(U))
    solved = dict(zip(needed.tolist(), loop.solve_shifted_many(np.exp(2j * np.pi * needed / N), model.b).T,
                      strict=True))
    X = np.column_stack([solved[int(k)] for k in bins])
    steady = (model.C @ X + model.d[:, None]) * U[bins]                   # (m, K): steady DFT of a period
    e = -_steady_period_state(u_period, solved)
    # bin 0 (the level) first, then the analysed bins: p_k = (I - A^N) e^{j theta_k} (e^{j theta_k} I - A)^-1 e
    shifts = np.concatenate([[1.0], jth])
    z = shifts * loop.solve_shifted_many(shifts, e)
    p = z - loop.apply_power(N, z)
    bin_target = fraction * np.linalg.norm(steady, axis=0)
    total = np.linalg.norm(steady)
    level_target = fraction * np.sqrt(2.0) * total          # N x the steady rms (norm over the outputs)
    if loop.s0 is not None:
        G = model.C @ loop.ZV
        modal = loop.M0 @ p

    def dft(s: int) -> np.ndarray:
        """(m, K + 1): the transient's DFT over the period starting at sample ``s``."""
        if loop.s0 is not None and s >= loop.s0:
            return G @ (np.exp((s - loop.s0) * loop.log_lam)[:, None] * modal)
        return model.C @ loop.apply_power(s, p)

    def settled(P: int) -> bool:
        seen = [dft((P + q) * N) for q in range(periods)]
        change = seen[-1] - seen[0]
        mean = np.mean(seen, axis=0)[:, 1:]
        return bool(np.all(np.linalg.norm(mean, axis=0) <= bin_target)
                    and np.linalg.norm(change[:, 1:]) <= fraction * total
                    and np.linalg.norm(change[:, 0]) <= level_target)

    if settled(0):
        return 0
    return _first_settled(settled, 0, 1, max_periods)
