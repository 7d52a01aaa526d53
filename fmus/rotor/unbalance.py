"""Steady-state synchronous unbalance response of an FE rotor.

An unbalance ``m e`` [kg m] at phase ``p`` on node ``n`` spinning at ``Omega`` gives the rotating force
``F_x = m e Omega^2 cos(Omega t + p)``, ``F_y = m e Omega^2 sin(Omega t + p)`` (turning with the spin,
from ``x`` to ``y``), i.e. complex amplitudes ``F_x = m e Omega^2 e^{ip}``, ``F_y = -i F_x``. The
response solves ``[K(Omega) + i Omega (C + Omega G) - Omega^2 M] q = F`` at each speed; with speed-dependent
supports, ``K`` and ``C`` are taken at that speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.rotor.assembly import RotorModel


@dataclass(frozen=True)
class UnbalanceResponse:
    """Complex amplitudes ``x``, ``y`` (s, p) [m] at stations ``stations`` over ``speeds`` (s,) [rad/s].

    ``major`` (s, p) is the orbit's semi-major axis [m].
    """

    speeds: np.ndarray
    stations: tuple[str, ...]
    x: np.ndarray
    y: np.ndarray

    @property
    def major(self) -> np.ndarray:
        # Ellipse semi-major axis from the forward/backward circular components.
        fw = np.abs(self.x + 1j * self.y) / 2
        bw = np.abs(self.x - 1j * self.y) / 2
        return fw + bw


def unbalance_response(model: RotorModel, speeds, *, unbalances, stations) -> UnbalanceResponse:
    """Unbalance response over ``speeds`` [rad/s].

    Parameters
    ----------
    model : RotorModel
    speeds : array_like, shape (s,)
    unbalances : sequence of (node, m_e [kg m], phase [rad]), keyword-only
    stations : sequence of str, keyword-only
        Station names where the response is returned.
    """
    speeds = np.asarray(speeds, float)
    nodes = [model.station_node(s) for s in stations]
    ix = [model.dof(n, "x") for n in nodes]
    iy = [model.dof(n, "y") for n in nodes]
    X = np.empty((speeds.size, len(nodes)), complex)
    Y = np.empty_like(X)
    for k, w in enumerate(speeds):
        M, C, G, K = model.matrices(w)
        F = np.zeros(model.n_dofs, complex)
        for node, me, phase in unbalances:
            fx = me * w**2 * np.exp(1j * phase)
            F[model.dof(node, "x")] += fx
            F[model.dof(node, "y")] += -1j * fx
        q = np.linalg.solve(K + 1j * w * (C + w * G) - w**2 * M, F)
        X[k], Y[k] = q[ix], q[iy]
    return UnbalanceResponse(speeds, tuple(stations), X, Y)
