"""Import of a given modal state space (e.g. the HMBTR Appendix B model) as a LinearRotorModel.

A modal model is ``eta_i'' + c_i eta_i' + k_i eta_i = sum_j b_ij F_j`` with outputs
``x_p = sum_i c_pi eta_i`` (and velocities ``v_p = sum_i c_pi eta_i'``). State order
``[eta_1..eta_r, eta_1'..eta_r']``. The modal coordinates keep the units of the source; only the input
and output matrices are converted to SI, once: ``B_SI = B_src / force_to_newton`` (per N instead of per
lbf) and ``C_SI = C_src * length_to_metre`` (m instead of in), so that ``x[m] = C_SI eta`` for
``F[N]`` exactly when ``x[in] = C_src eta`` for ``F[lbf]`` in the source model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fmus.rotor.linear import LinearRotorModel


@dataclass(frozen=True)
class ModalStateSpace:
    """A modal rotor model in source units plus the factors that convert it to SI.

    Attributes
    ----------
    stiffness : (r,) ndarray
        Modal stiffness ``omega_i^2`` [1/s^2] (zero for rigid-body modes).
    damping : (r,) ndarray
        Modal damping ``2 zeta_i omega_i`` [1/s].
    input_shapes : (r, m) ndarray
        ``B`` rows of ``eta''``, per source force unit.
    output_shapes : (p, r) ndarray
        ``C`` displacement rows, source length unit per modal coordinate.
    inputs : tuple of str
        Input names, ``"<station>.Fx"`` etc.
    outputs : tuple of str
        Displacement output names ``"<station>.x"``; velocities ``".vx"`` are added.
    force_to_newton, length_to_metre : float
        Size of the source force and length units in N and m.
    gyroscopic : (r, r) ndarray or None
        Modal gyroscopic matrix per rad/s, source units (``eta'' += -Omega G eta'``); None if absent.
    """

    stiffness: np.ndarray
    damping: np.ndarray
    input_shapes: np.ndarray
    output_shapes: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    force_to_newton: float = 1.0
    length_to_metre: float = 1.0
    gyroscopic: np.ndarray | None = None
    name: str = ""
    description: str = ""
    metadata: dict = field(default_factory=dict)

    @property
    def n_modes(self) -> int:
        return self.stiffness.size


def to_linear_model(modal: ModalStateSpace, *, n_modes: int | None = None) -> LinearRotorModel:
    """Build the SI :class:`LinearRotorModel` of a modal model, optionally keeping the first ``n_modes``."""
    r = modal.n_modes if n_modes is None else min(int(n_modes), modal.n_modes)
    k, c = modal.stiffness[:r], modal.damping[:r]
    b = modal.input_shapes[:r] / modal.force_to_newton  # eta'' per N
    cx = modal.output_shapes[:, :r] * modal.length_to_metre  # m per eta
    A0 = np.zeros((2 * r, 2 * r))
    A0[:r, r:] = np.eye(r)
    A0[r:, :r] = -np.diag(k)
    A0[r:, r:] = -np.diag(c)
    A1 = np.zeros_like(A0)
    if modal.gyroscopic is not None:
        A1[r:, r:] = -modal.gyroscopic[:r, :r]
    B = np.vstack([np.zeros((r, b.shape[1])), b])
    p = cx.shape[0]
    C = np.zeros((2 * p, 2 * r))
    C[:p, :r] = cx
    C[p:, r:] = cx
    vel = tuple(_velocity_name(o) for o in modal.outputs)
    return LinearRotorModel(
        A0,
        A1,
        B,
        C,
        np.zeros((2 * p, b.shape[1])),
        tuple(modal.inputs),
        tuple(modal.outputs) + vel,
        description=modal.description or f"modal model {modal.name}, {r} modes",
        metadata=dict(modal.metadata),
    )


def _velocity_name(output: str) -> str:
    station, _, comp = output.rpartition(".")
    return f"{station}.v{comp}"
