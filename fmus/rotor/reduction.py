"""Reduction of an FE rotor to a :class:`~fmus.rotor.linear.LinearRotorModel` with named station I/O.

Modal truncation: the lowest ``n_modes`` undamped modes of ``(sym K, M)`` (rigid-body modes are the
lowest, so they are always kept), mass-normalized; state ``[eta, eta']``,
``A0 = [[0, I], [-Phi^T K Phi, -Phi^T C Phi]]``, ``A1 = [[0, 0], [0, -Phi^T G Phi]]``.

Guyan (static condensation): masters are the lateral DOFs ``x, y, theta_x, theta_y`` of the input and
output stations; ``T = [I; -K_ss^-1 K_sm]``, state ``[q_m, q_m']`` with ``A`` from ``T^T M T`` etc.
Guyan needs the slave DOFs restrained (``K_ss`` non-singular).

Speed-dependent support coefficients are frozen at ``speed`` (the ``A0 + Omega A1`` contract only carries
the gyroscopic speed dependence).

Moving base: the FE coordinates are relative to a frame that may move (a ship, a shaker), see
:mod:`fmus.rotor.moving_base`. The loads linear in the frame motion are model inputs: ``base.ax``, ``base.ay``
[m/s^2] (frame-origin acceleration; ``-M r a`` with ``r`` the rigid translation) and ``base.alphax``,
``base.alphay`` [rad/s^2] (angular acceleration), plus ``base.az`` and ``base.alphaz`` in 6-DOF models, so
displacement outputs are relative to the frame. The terms that are products of the frame's angular velocity
with the state or the spin (Coriolis, parametric stiffness, gyroscopic moment) are the model's
:class:`~fmus.rotor.moving_base.MovingBaseTerms`, projected on the same basis; the rotor FMU integrates them.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from fmus.rotor import moving_base
from fmus.rotor.assembly import RotorModel
from fmus.rotor.linear import LinearRotorModel


def _io_rows(model: RotorModel, inputs, outputs, planar):
    comps = ("x",) if planar else ("x", "y")
    in_names, in_dofs, out_names, out_dofs = [], [], [], []
    for s in inputs:
        for c in comps:
            in_names.append(f"{s}.F{c}")
            in_dofs.append(model.dof(model.station_node(s), c))
    # 6-DOF models also give the axial displacement and the torsion angle (rad) of every output station.
    out_comps = comps + (("z", "theta_z") if "theta_z" in model.dof_names and not planar else ())
    for s in outputs:
        for c in out_comps:
            out_names.append(f"{s}.{c}")
            out_dofs.append(model.dof(model.station_node(s), c))
    return in_names, np.array(in_dofs), out_names, np.array(out_dofs)


_LINEAR_BASE_INPUTS = ("ax", "ay", "az", "alphax", "alphay", "alphaz")


def _base_terms(model: RotorModel, T: np.ndarray, planar: bool):
    """Frame-motion inputs ``(names, (r, k) loads)`` and the moving-base terms on the basis ``T``."""
    terms = moving_base.second_order_terms(model)
    keys = [k for k in _LINEAR_BASE_INPUTS if k in terms.linear_loads and not (planar and k in ("ay", "alphax"))]
    loads = np.column_stack([T.T @ terms.linear_loads[k] for k in keys])
    return [f"base.{k}" for k in keys], loads, terms


def _state_space(Mr, Cr, Gr, Kr, Tin, Tout, in_names, out_names, description, metadata, base=None):
    r = Mr.shape[0]
    cho = sla.cho_factor(Mr)
    terms = None
    if base is not None:
        base_names, base_loads, full_terms, T = base
        Tin = np.hstack([Tin, base_loads])
        in_names = list(in_names) + base_names
        terms = moving_base.reduce_terms(full_terms, T, lambda X: sla.cho_solve(cho, X))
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
        base=terms,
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
    _refuse_magnetic_bearings(model)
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
        base=(*_base_terms(model, phi, planar), phi),
    )


def guyan_reduction(
    model: RotorModel, inputs, outputs, *, speed: float = 0.0, planar: bool = False
) -> LinearRotorModel:
    """Guyan condensation onto the lateral DOFs of the input and output stations."""
    _refuse_magnetic_bearings(model)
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
        base=(*_base_terms(model, T, planar), T),
    )


def _refuse_magnetic_bearings(model: RotorModel):
    # a [[magnetic_bearings]] element is for modes/Campbell; in co-simulation the controller and amplifier
    # FMUs are the bearing, so the rotor FMU must not contain it a second time
    if getattr(model, "magnetic_bearings", ()):
        raise ValueError("a rotor with [[magnetic_bearings]] is not reduced to an FMU model (the controller and "
                         "amplifier FMUs are the bearing in co-simulation); remove them for the FMU")
