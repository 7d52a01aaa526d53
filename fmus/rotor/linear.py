"""Linear rotor model in state-space form: the contract between the rotor physics and its users.

Every rotor description (finite-element model after reduction, or an imported modal state space such as
the HMBTR Appendix B model) is turned into a :class:`LinearRotorModel`::

    x' = (A0 + Omega * A1) x + B u,     y = C x + D u

with ``Omega`` the spin speed [rad/s] (``A1`` carries the gyroscopic coupling; it is zero for a model
without gyroscopics). Inputs are forces at named stations, outputs displacements and velocities there.

Naming convention (stable, used by the FMU and SSP connectors):

- inputs  ``"<station>.Fx"``, ``"<station>.Fy"``  [N]
- outputs ``"<station>.x"``, ``"<station>.y"``  [m] and ``"<station>.vx"``, ``"<station>.vy"``  [m/s]

A planar model (one radial plane) has only the ``x`` names. ``x`` and ``y`` are the two lateral directions
of the rotor frame, right-handed with the spin axis ``z`` from drive end to non-drive end.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from fmus.rotor.moving_base import MovingBaseTerms


@dataclass(frozen=True)
class LinearRotorModel:
    """Continuous-time linear rotor model ``x' = (A0 + Omega A1) x + B u, y = C x + D u``.

    Attributes
    ----------
    A0 : (n, n) ndarray
        State matrix at standstill [1/s, 1/s^2 blocks].
    A1 : (n, n) ndarray
        Speed-proportional part of the state matrix per rad/s (gyroscopics); zeros if none.
    B : (n, m) ndarray
        Input matrix, inputs are forces [N].
    C : (p, n) ndarray
        Output matrix, outputs are displacements [m] and velocities [m/s].
    D : (p, m) ndarray
        Feedthrough (zero for force-to-displacement models).
    inputs, outputs : tuple of str
        Names following the module's convention.
    description : str
        Where the model came from (file, reduction used).
    metadata : dict
        Station positions and the like, carried with the model.
    base : MovingBaseTerms or None
        The terms of a rotating frame (Coriolis, parametric stiffness, gyroscopic moment of the frame's
        rate; :mod:`fmus.rotor.moving_base`); None for models without them (imported modal models).
    """

    A0: np.ndarray
    A1: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    description: str = ""
    metadata: dict = field(default_factory=dict)
    base: MovingBaseTerms | None = None

    def __post_init__(self):
        n = self.A0.shape[0]
        m, p = len(self.inputs), len(self.outputs)
        if self.A0.shape != (n, n) or self.A1.shape != (n, n):
            raise ValueError(f"A0/A1 must be ({n}, {n}); got {self.A0.shape}, {self.A1.shape}")
        if self.B.shape != (n, m) or self.C.shape != (p, n) or self.D.shape != (p, m):
            raise ValueError(f"B, C, D shapes {self.B.shape}, {self.C.shape}, {self.D.shape} do not match "
                             f"n={n}, {m} inputs, {p} outputs")

    @property
    def n_states(self) -> int:
        return self.A0.shape[0]

    def A(self, speed: float = 0.0) -> np.ndarray:
        """State matrix at spin speed ``speed`` [rad/s]. Returns (n, n)."""
        return self.A0 + speed * self.A1 if speed else self.A0

    def input_index(self, name: str) -> int:
        try:
            return self.inputs.index(name)
        except ValueError:
            raise KeyError(f"rotor model has no input {name!r}; inputs: {', '.join(self.inputs)}") from None

    def output_index(self, name: str) -> int:
        try:
            return self.outputs.index(name)
        except ValueError:
            raise KeyError(f"rotor model has no output {name!r}; outputs: {', '.join(self.outputs)}") from None


def zoh_discretize(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization over step ``h`` [s].

    Returns ``(Ad, Bd)`` with ``Ad = exp(A h)`` (n, n) and ``Bd = int_0^h exp(A s) ds B`` (n, m), from
    one matrix exponential of the augmented matrix ``[[A, B], [0, 0]] h`` (Van Loan), which stays exact
    for singular ``A`` (rigid-body modes).
    """
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A * h
    aug[:n, n:] = B * h
    e = expm(aug)
    return e[:n, :n], e[:n, n:]


def phi_matrices(A: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``h phi_1(A h)`` and ``h phi_2(A h)`` [s] (each (n, n)) of the exponential integrators.

    ``phi_1(z) = (e^z - 1)/z``, ``phi_2(z) = (e^z - 1 - z)/z^2``, from the exponential of the block matrix
    ``[[A, I, 0], [0, 0, I], [0, 0, 0]] h`` (Van Loan), whose first block row is
    ``[e^{Ah}, h phi_1, h^2 phi_2]``; exact for singular ``A`` (rigid-body modes).
    """
    n = A.shape[0]
    aug = np.zeros((3 * n, 3 * n))
    aug[:n, :n] = A * h
    aug[:n, n:2 * n] = np.eye(n) * h
    aug[n:2 * n, 2 * n:] = np.eye(n) * h
    e = expm(aug)
    return e[:n, n:2 * n], e[:n, 2 * n:] / h


def etdrk2_correction(x_next, x, P1, P2, dA, b) -> np.ndarray:
    """Turn the ZOH step ``x_next = e^{Ah} x + Bd u`` into the ETDRK2 step of ``x' = A x + B u + dA x + b``.

    Second-order exponential Runge-Kutta (Cox and Matthews 2002, "ETD2RK"), with ``N(x) = dA x + b``
    constant over the step: ``a = e^{Ah} x + Bd u + h phi_1 N(x)``, ``x+ = a + h phi_2 (N(a) - N(x))``.
    Exact when ``dA = 0``. ``x_next`` (n,) is updated in place and returned; ``P1, P2`` from
    :func:`phi_matrices`; ``dA`` (n, n) and ``b`` (n,) may be None (zero).
    """
    n0 = b.copy() if b is not None else np.zeros_like(x)
    if dA is not None:
        n0 += dA @ x
    x_next += P1 @ n0
    if dA is not None:
        x_next += P2 @ (dA @ (x_next - x))
    return x_next
