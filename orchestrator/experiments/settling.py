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
``fraction`` of the steady response ``|C X + d|``. ``A^S`` is applied
to vectors through the binary powers ``A^(2^j)``, computed once per loop, so no eigenvector basis is needed
(a sampled loop's delay lines make ``A`` defective, and its lightly damped modes make eigenvectors
ill-conditioned).

Hand-written (no library computes it): scipy/python-control give poles and steady-state responses, not the
settle time of a windowed harmonic fit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

__all__ = ["TransientModel", "transient_model", "settle_samples"]


@dataclass(frozen=True, eq=False)
class TransientModel:
    """A discrete loop for one excited input, with the binary powers of ``A`` (shared between inputs).

    Attributes
    ----------
    A : (n, n) ndarray
    b : (n,) ndarray
        The excited input's column of ``B``.
    C : (m, n) ndarray
        The measured outputs' rows.
    d : (m,) ndarray
    powers : list of (n, n) ndarray
        ``A^(2^j)``, j = 0, 1, ... (extended on demand).
    spectral_radius : float
    """

    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    d: np.ndarray
    powers: list = field(repr=False)
    spectral_radius: float

    def power(self, j: int) -> np.ndarray:
        """``A^(2^j)``."""
        while j >= len(self.powers):
            self.powers.append(self.powers[-1] @ self.powers[-1])
        return self.powers[j]

    def apply_power(self, s: int, v: np.ndarray) -> np.ndarray:
        """``A^s v`` for an integer ``s >= 0``."""
        j = 0
        while s:
            if s & 1:
                v = self.power(j) @ v
            s >>= 1
            j += 1
        return v


def transient_model(A, B, C, D, input_index: int, output_indices, *, like: TransientModel | None = None
                    ) -> TransientModel:
    """The loop ``(A, B, C, D)`` (discrete) seen from input ``input_index`` at the given outputs.

    ``like``: a model of the same ``A`` (another input) whose powers and spectral radius are reused.
    """
    A = np.asarray(A, float)
    if like is not None and like.A is not A and not np.array_equal(like.A, A):
        like = None
    powers = like.powers if like is not None else [A]
    rho = like.spectral_radius if like is not None else float(np.max(np.abs(np.linalg.eigvals(A)), initial=0.0))
    idx = list(output_indices)
    return TransientModel(A, np.asarray(B, float)[:, input_index], np.asarray(C, float)[idx],
                          np.asarray(D, float)[idx, input_index], powers, rho)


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
    n = model.A.shape[0]
    w = 2.0 * np.pi * frequency_hz * step_size
    lu = linalg.lu_factor(np.exp(1j * w) * np.eye(n) - model.A)
    X = linalg.lu_solve(lu, model.b)
    target = fraction * np.linalg.norm(model.C @ X + model.d) * window / 2.0
    if target == 0.0:
        return 0
    e = -X.imag
    # p = sum_{m<W} (e^{-jw} A)^m e = (I - e^{-jwW} A^W)(I - e^{-jw} A)^{-1} e, and
    # I - e^{-jw} A = e^{-jw} (e^{jw} I - A): the same factorization.
    z = np.exp(1j * w) * linalg.lu_solve(lu, e)
    rot = np.exp(-1j * w * window)
    Az, Ae = model.apply_power(window, np.column_stack([z, e])).T
    p = z - rot * Az
    q2 = rot * (Az - rot * model.apply_power(window, Az))  # = e^{-jwW} A^W p: window 2 against window 1
    # The run's check also wants the non-harmonic rest of the last window small: the transient itself at
    # 8 instants of that window bounds it (its peak over the window, not only its harmonic share).
    rest = [Ae]
    for _ in range(7):
        rest.append(model.apply_power(window // 8, rest[-1]))
    vectors = np.column_stack([q2, q2 - p, np.column_stack(rest) * (window / 2.0)])

    def worst(v: np.ndarray) -> float:
        return float(np.linalg.norm(model.C @ v, axis=0).max())

    if worst(vectors) <= target:
        return 0
    # Double to a settled length (v = A^s vectors by one product with A^(2^j) per doubling), then bisect
    # below it with the same products, to 1.5 %.
    j, v = 0, vectors
    while True:
        s = 1 << j
        v = model.apply_power(1, v) if j == 0 else model.power(j - 1) @ v   # v = A^s vectors
        if s >= max_samples:
            break
        if worst(v) <= target:
            break
        j += 1
    if s >= max_samples and worst(v) > target:
        return max_samples
    lo, v_lo = (s // 2, None) if j > 0 else (0, vectors)
    if v_lo is None:
        v_lo = model.apply_power(lo, vectors)
    hi = s
    step = j - 2
    while hi - lo > max(1, hi // 64) and step >= 0:  # 1.5 % is as close as a settle time needs to be
        mid = lo + (1 << step)
        v_mid = model.power(step) @ v_lo
        if worst(v_mid) <= target:
            hi = mid
        else:
            lo, v_lo = mid, v_mid
        step -= 1
    return min(hi, max_samples)
