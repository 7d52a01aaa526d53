"""Reduction of an FE rotor to a :class:`~fmus.rotor.linear.LinearRotorModel` with named station I/O.

Modal truncation: the lowest ``n_modes`` undamped modes of ``(sym K, M)`` (rigid-body modes are the
lowest, so they are always kept), mass-normalized; state ``[eta, eta']``,
``A0 = [[0, I], [-Phi^T K Phi, -Phi^T C Phi]]``, ``A1 = [[0, 0], [0, -Phi^T G Phi]]``.

Guyan (static condensation): masters are the lateral DOFs ``x, y, theta_x, theta_y`` of the input and
output stations; ``T = [I; -K_ss^-1 K_sm]``, state ``[q_m, q_m']`` with ``A`` from ``T^T M T`` etc.
Guyan needs the slave DOFs restrained (``K_ss`` non-singular).

Speed-dependent support coefficients are frozen at ``speed`` (the ``A0 + Omega A1`` contract only carries
the gyroscopic speed dependence).

Base translation: the FE coordinates are relative to a frame that may accelerate (a ship, a shaker). A frame
acceleration ``a`` along x (y) loads every DOF with the inertial force ``-M r a``, ``r`` the rigid translation
along x (y); the reduced models carry it as inputs ``base.ax`` (and ``base.ay``) [m/s^2], so displacement
outputs are relative to the frame. (Base rotation terms - Coriolis, gyroscopic coupling with the frame's
angular velocity, parametric stiffness - are not in the linear model.)
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from fmus.rotor.assembly import RotorModel
from fmus.rotor.linear import LinearRotorModel


def _io_rows(model: RotorModel, inputs, outputs, planar):
    comps = ("x",) if planar else ("x", "y")
    in_names, in_dofs, out_names, out_dofs = [], [], [], []
    for s in inputs:
        for c in comps:
            in_names.append(f"{s}.F{c}")
            in_dofs.append(model.dof(model.station_node(s), c))
    for s in outputs:
        for c in comps:
            out_names.append(f"{s}.{c}")
            out_dofs.append(model.dof(model.station_node(s), c))
    return in_names, np.array(in_dofs), out_names, np.array(out_dofs)


def _base_loads(model: RotorModel, T: np.ndarray, planar: bool) -> tuple[list[str], np.ndarray]:
    """Reduced inertial loads ``T^T (-M r)`` of a unit frame acceleration along x (and y); (r, 1 or 2)."""
    names, cols = [], []
    for c in ("x",) if planar else ("x", "y"):
        rvec = np.zeros(model.n_dofs)
        rvec[[model.dof(n, c) for n in range(model.n_nodes)]] = 1.0
        names.append(f"base.a{c}")
        cols.append(T.T @ (-model.M @ rvec))
    return names, np.column_stack(cols)


def _state_space(Mr, Cr, Gr, Kr, Tin, Tout, in_names, out_names, description, metadata, base=None):
    if base is not None:
        base_names, base_loads = base
        Tin = np.hstack([Tin, base_loads])
        in_names = list(in_names) + base_names
    r = Mr.shape[0]
    cho = sla.cho_factor(Mr)
    A0 = np.zeros((2 * r, 2 * r))
    A0[:r, r:] = np.eye(r)
    A0[r:, :r] = -sla.cho_solve(cho, Kr)
    A0[r:, r:] = -sla.cho_solve(cho, Cr)
    A1 = np.zeros_like(A0)
    A1[r:, r:] = -sla.cho_solve(cho, Gr)
    B = np.vstack([np.zeros((r, Tin.shape[1])), sla.cho_solve(cho, Tin)])
    p = Tout.shape[0]
    C = np.zeros((2 * p, 2 * r))
    C[:p, :r] = Tout
    C[p:, r:] = Tout
    vel = [f"{o.rpartition('.')[0]}.v{o.rpartition('.')[2]}" for o in out_names]
    return LinearRotorModel(
        A0,
        A1,
        B,
        C,
        np.zeros((2 * p, len(in_names))),
        tuple(in_names),
        tuple(out_names) + tuple(vel),
        description=description,
        metadata=metadata,
    )


def modal_reduction(
    model: RotorModel, inputs, outputs, *, n_modes: int = 10, speed: float = 0.0, planar: bool = False
) -> LinearRotorModel:
    """Modal truncation to ``n_modes`` modes (2 ``n_modes`` states); see the module docstring.

    Parameters
    ----------
    model : RotorModel
    inputs, outputs : sequence of str
        Station names; forces ``.Fx/.Fy`` [N] in, displacements/velocities out.
    n_modes : int, keyword-only
    speed : float, keyword-only
        Speed [rad/s] at which speed-dependent supports are evaluated.
    planar : bool, keyword-only
        Only the ``x`` channels (the modes still include both planes unless decoupled).
    """
    M, C, G, K = model.matrices(speed)
    n_modes = min(n_modes, M.shape[0])
    _, phi = sla.eigh(0.5 * (K + K.T), M, subset_by_index=[0, n_modes - 1])
    in_names, in_dofs, out_names, out_dofs = _io_rows(model, inputs, outputs, planar)
    return _state_space(
        phi.T @ M @ phi,
        phi.T @ C @ phi,
        phi.T @ G @ phi,
        phi.T @ K @ phi,
        phi[in_dofs].T,
        phi[out_dofs],
        in_names,
        out_names,
        f"{model.name}: modal truncation to {n_modes} modes",
        {"method": "modal"},
        base=_base_loads(model, phi, planar),
    )


def guyan_reduction(
    model: RotorModel, inputs, outputs, *, speed: float = 0.0, planar: bool = False
) -> LinearRotorModel:
    """Guyan condensation onto the lateral DOFs of the input and output stations."""
    M, C, G, K = model.matrices(speed)
    nodes = sorted({model.station_node(s) for s in (*inputs, *outputs)})
    master = np.array([model.dof(n, d) for n in nodes for d in ("x", "y", "theta_x", "theta_y")])
    slave = np.setdiff1d(np.arange(model.n_dofs), master)
    T = np.zeros((model.n_dofs, master.size))
    T[master, np.arange(master.size)] = 1.0
    try:
        T[slave] = -sla.solve(K[np.ix_(slave, slave)], K[np.ix_(slave, master)])
    except sla.LinAlgError:
        raise ValueError(
            "Guyan reduction: slave DOFs are unrestrained (K_ss singular); use method 'modal'"
        ) from None
    in_names, in_dofs, out_names, out_dofs = _io_rows(model, inputs, outputs, planar)
    return _state_space(
        T.T @ M @ T,
        T.T @ C @ T,
        T.T @ G @ T,
        T.T @ K @ T,
        T[in_dofs].T,
        T[out_dofs],
        in_names,
        out_names,
        f"{model.name}: Guyan reduction to {master.size} DOFs",
        {"method": "guyan"},
        base=_base_loads(model, T, planar),
    )
