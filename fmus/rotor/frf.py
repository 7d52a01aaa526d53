"""Receptance frequency response of an FE rotor or a linear rotor model.

FE: ``H(w) = [K + i w (C + Omega G) - w^2 M]^-1`` restricted to the chosen DOFs [m/N].
State space: ``H(w) = C_d (i w I - A)^-1 B`` with ``C_d`` the displacement output rows [m/N].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.rotor.assembly import RotorModel
from fmus.rotor.linear import LinearRotorModel


@dataclass(frozen=True)
class Receptance:
    """Receptance ``H[f, out, in]`` [m/N] at ``frequency_hz`` (f,) for named outputs and inputs."""

    frequency_hz: np.ndarray
    H: np.ndarray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    speed: float


def _fe_dof(model: RotorModel, name: str) -> int:
    station, _, comp = name.rpartition(".")
    comp = comp[1:] if comp.startswith("F") else comp
    return model.dof(model.station_node(station), comp)


def receptance(model, frequency_hz, *, inputs, outputs, speed: float = 0.0) -> Receptance:
    """Receptance from forces ``inputs`` (e.g. "AMB_DE.Fx") to displacements ``outputs`` ("disk.x").

    Parameters
    ----------
    model : RotorModel or LinearRotorModel
    frequency_hz : array_like, shape (f,)
        Excitation frequencies [Hz].
    inputs, outputs : sequence of str, keyword-only
    speed : float, keyword-only
        Spin speed [rad/s].
    """
    f = np.asarray(frequency_hz, float)
    w = 2 * np.pi * f
    H = np.empty((f.size, len(outputs), len(inputs)), complex)
    if isinstance(model, LinearRotorModel):
        A = model.A(speed)
        B = model.B[:, [model.input_index(i) for i in inputs]]
        C = model.C[[model.output_index(o) for o in outputs]]
        eye = np.eye(A.shape[0])
        for k, wk in enumerate(w):
            H[k] = C @ np.linalg.solve(1j * wk * eye - A, B)
    else:
        M, Cm, G, K = model.matrices(speed)
        D = Cm + speed * G
        ii = [_fe_dof(model, i) for i in inputs]
        oo = [_fe_dof(model, o) for o in outputs]
        rhs = np.zeros((model.n_dofs, len(ii)))
        rhs[ii, np.arange(len(ii))] = 1.0
        for k, wk in enumerate(w):
            H[k] = np.linalg.solve(K + 1j * wk * D - wk**2 * M, rhs)[oo]
    return Receptance(f, H, tuple(outputs), tuple(inputs), float(speed))
