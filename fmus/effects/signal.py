"""Discrete models of the signal-path effects, in the read-after-step form of a co-simulation step.

The master sets the input ``u_k`` at ``t_k``, calls ``doStep(t_k, h)`` and reads the output: for a block
with state ``s`` the state becomes ``s_(k+1) = A s_k + B u_k`` and the output read is
``y_k = C s_(k+1) + D u_k`` (the convention of :class:`orchestrator.linear_system.DiscreteComponent`).
Every block has two channels; the identity (gain I, zero lag, zero delay) is exactly transparent
(``y_k = u_k``), so a spliced block with its nominal parameters leaves a Gauss-Seidel loop unchanged.

- Gain matrix ``G`` (2x2, [1]): ``y_k = G u_k`` (no state).
- First-order lag of time constant ``tau_j`` [s] per channel, input held over the step (exact ZOH):
  ``s_(k+1) = a s_k + (1 - a) u_k``, ``a = exp(-h / tau)``, output the state at the end of the step,
  ``y_k = s_(k+1)``; ``tau = 0`` is a pass-through.
  (The settled output of a constant input is that input: DC gain 1 for all three.)
- Transport delay ``d_j = (n + a) h`` [s] per channel: the output over the step is the held input
  delayed by ``d``, averaged over the step: ``y_k = (1 - a) u_(k-n) + a u_(k-n-1)`` (phase ``-omega d`` well
  below the Nyquist frequency; ``d = 0`` is a pass-through).
"""

from __future__ import annotations

import math

import numpy as np

N_CHANNELS = 2


def gain_matrix(G) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of ``y = G u`` (``G`` (2, 2))."""
    G = np.asarray(G, float).reshape(N_CHANNELS, N_CHANNELS)
    return np.zeros((0, 0)), np.zeros((0, N_CHANNELS)), np.zeros((N_CHANNELS, 0)), G.copy()


def first_order_lag(tau, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of a first-order lag per channel (``tau`` (2,) [s] >= 0) at step ``h`` [s]."""
    tau = np.asarray(tau, float).reshape(N_CHANNELS)
    if np.any(tau < 0) or not np.all(np.isfinite(tau)):
        raise ValueError(f"lag time constants must be finite and >= 0, got {tau.tolist()}")
    a = np.array([math.exp(-h / t) if t > 0 else 0.0 for t in tau])
    return np.diag(a), np.diag(1 - a), np.eye(N_CHANNELS), np.zeros((N_CHANNELS, N_CHANNELS))


def transport_delay(delay, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of a transport delay per channel (``delay`` (2,) [s] >= 0) at step ``h`` [s].

    State: per channel the past inputs ``u_(k-1) .. u_(k-L)``, ``L = n + 2`` slots (after the step they hold
    ``u_k .. u_(k-L+1)``, from which the output is read).
    """
    delay = np.asarray(delay, float).reshape(N_CHANNELS)
    if np.any(delay < 0) or not np.all(np.isfinite(delay)):
        raise ValueError(f"delays must be finite and >= 0, got {delay.tolist()}")
    blocks = []
    for d in delay:
        n = int(math.floor(d / h + 1e-9))
        a = max(d / h - n, 0.0)
        if a < 1e-9:
            a = 0.0
        L = n + 2
        A = np.eye(L, k=-1)
        B = np.zeros((L, 1))
        B[0, 0] = 1.0
        C, D = np.zeros((1, L)), np.zeros((1, 1))
        C[0, n] += 1.0 - a      # u_(k-n) sits in slot n after the step
        C[0, n + 1] += a
        blocks.append((A, B, C, D))
    return _diagonal(blocks)


def _diagonal(blocks):
    from scipy.linalg import block_diag

    A = block_diag(*[b[0] for b in blocks])
    B = block_diag(*[b[1] for b in blocks])
    C = block_diag(*[b[2] for b in blocks])
    D = block_diag(*[b[3] for b in blocks])
    return A, B, C, D


class SignalBlock:
    """Steps one of the models above: ``step(u)`` returns ``y_k`` and advances the state.

    The state starts at the steady state of the first input (:meth:`settle`), so a block spliced into a
    loop that starts away from zero (a levitation from an offset) adds no start-up transient.
    """

    def __init__(self, matrices):
        self.A, self.B, self.C, self.D = matrices
        self.s = np.zeros(self.A.shape[0])

    def settle(self, u) -> None:
        n = self.A.shape[0]
        if n:
            self.s = np.linalg.solve(np.eye(n) - self.A, self.B @ np.asarray(u, float))

    def output(self, u) -> np.ndarray:
        """The output at rest (state settled) or right after a step with input ``u``."""
        return self.C @ self.s + self.D @ np.asarray(u, float)

    def step(self, u) -> np.ndarray:
        u = np.asarray(u, float)
        self.s = self.A @ self.s + self.B @ u
        return self.output(u)
