"""Rotor on a moving base: the terms a rotating, accelerating frame adds to the FE equations of motion.

The FE coordinates ``q`` are relative to a rigid frame R (the ship hull, the shaker table) whose origin O is
the rotor axis at ``z = 0`` (node 0). R moves with linear acceleration ``a`` of O, angular velocity ``w``
and angular acceleration ``alpha`` (all components in R, SI). The rotor spins at ``Omega`` relative to R.
Gravity ``g`` (in R) enters like ``-a``.

Derivation (ours; the seeds' matrices, Soni App. A and Briend eq. 1 after Dakel et al. [32], are the same
physics but the extracted texts are illegible). A material point at ``r = r0 + u`` has the absolute
acceleration ``a + u'' + 2 w x u' + alpha x r + w x (w x r)``; a cross-section with tilts ``theta`` and spin
has the angular momentum ``Id (w + theta') + (Ip - Id)(w . e3) e3 + Ip Omega e3`` about its tilted axis
``e3 = (theta_y, -theta_x, 1)``, whose rate in R plus ``w x H`` is the moment it needs (Euler). Linear in
``q`` and exact in ``w``, the equations become::

    M q'' + (C + Omega G + wz Cz) q' + (K + sum_k c_k(w, alpha, Omega) K_k) q
        = f - M T (a - g) - M Theta alpha - sum_j d_j(w, Omega) F_j

with, for the lateral DOFs (``J`` the 90 degree rotation of the deflected shape about z, ``P = J G`` the
polar-inertia matrix, ``M_r`` the diametral (rotary) and ``M_t = M - M_r`` the translational inertia,
``Pi(Q)`` a 2x2 plane operator ``Q`` applied to the x-z / y-z plane coordinates ``(x, theta_y)``,
``(y, -theta_x)`` of every node)::

    Cz             = G + 2 M J                     (Coriolis and gyroscopic share of a roll rate wz)
    K_alphaz       = M J + G                       (roll acceleration)
    K_wz*Omega     = P                             (spin times roll rate)
    K_wz^2         = P - M                         (centrifugal, roll)
    K_wx^2, K_wy^2, K_wx*wy = M_t Pi(Q) + (P - M_r) Pi(R^T Q R)   (centrifugal of the lateral rates;
                     Q = [[-wy^2, wx wy], [wx wy, -wx^2]] split by monomial, R the 90 degree rotation)
    F_wz*wx  = M Theta_y + G Theta_x,  F_wz*wy = -M Theta_x + G Theta_y      (centripetal + gyroscopic)
    F_Omega*wx = G Theta_x,            F_Omega*wy = G Theta_y                 (gyroscopic moment of a
                                                                             pitching/yawing frame)

``T`` are the rigid translation fields and ``Theta`` the rigid rotation fields about O (the
columns of the inertial loads). For a frame turning at a constant ``wz`` about the spin axis, the terms are
exactly those of viewing the inertial solution from a rotating frame (tested: the undamped spectrum shifts
by ``wz``), and a constant pitch rate gives the textbook gyroscopic moment ``Ip Omega w`` (tested).

6-DOF models add: the axial translation and torsion rows of ``T``, ``Theta`` (roll acceleration drives
torsion, Briend Section 3.4) and the axial stretch ``(wx^2 + wy^2) z``. Not modelled (stated): the
Coriolis and centripetal couplings between the axial or torsion DOFs and the lateral ones
(``2 w x u'`` with an axial ``u``, of order ``w u'``), which need the cross-plane consistent mass.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fmus.rotor.assembly import RotorModel

# Coefficient monomials of the state-dependent (parametric) terms, and of the product forcing terms.
# Each name is a product of the frame rates/accelerations and the spin (see coefficients()).
STATE_TERMS = ("wz", "alphaz", "wz*Omega", "wz^2", "wx^2", "wy^2", "wx*wy")
FORCING_TERMS = ("wz*wx", "wz*wy", "Omega*wx", "Omega*wy", "wx^2+wy^2")

_R90 = np.array([[0.0, -1.0], [1.0, 0.0]])
_Q_PARTS = {
    "wy^2": np.array([[-1.0, 0.0], [0.0, 0.0]]),
    "wx^2": np.array([[0.0, 0.0], [0.0, -1.0]]),
    "wx*wy": np.array([[0.0, 1.0], [1.0, 0.0]]),
}


@dataclass(frozen=True)
class MovingBaseTerms:
    """The base-rotation terms of a rotor model in first-order form ``x' = A x + B u``.

    Attributes
    ----------
    state : dict str -> (n, n) ndarray
        ``dA/dc`` per monomial of :data:`STATE_TERMS`: the state matrix gains ``sum_k c_k state[k]``.
    forcing : dict str -> (n,) ndarray
        ``dx'/dd`` per monomial of :data:`FORCING_TERMS` (absent monomials are zero).
    """

    state: dict
    forcing: dict

    def premultiplied(self, L: np.ndarray) -> MovingBaseTerms:
        """The terms of ``x' = L (A x + B u)`` (e.g. an added mass's ``M^-1`` update). ``L`` (n, n)."""
        return MovingBaseTerms({k: L @ v for k, v in self.state.items()}, {k: L @ v for k, v in self.forcing.items()})

    def padded(self, n: int) -> MovingBaseTerms:
        """The terms with zero rows/columns appended up to ``n`` states (states the frame does not act on)."""
        m = next(iter(self.state.values())).shape[0]

        def pad(v):
            return np.pad(v, [(0, n - m)] * v.ndim)

        return MovingBaseTerms({k: pad(v) for k, v in self.state.items()}, {k: pad(v) for k, v in self.forcing.items()})

    def state_matrix(self, c: dict) -> np.ndarray | None:
        """``sum_k c_k state[k]`` for the non-zero coefficients ``c``; None if all are zero. (n, n)."""
        out = None
        for k, v in c.items():
            if v and k in self.state:
                out = v * self.state[k] if out is None else out + v * self.state[k]
        return out

    def forcing_vector(self, d: dict) -> np.ndarray | None:
        """``sum_j d_j forcing[j]`` for the non-zero coefficients ``d``; None if all are zero. (n,)."""
        out = None
        for k, v in d.items():
            if v and k in self.forcing:
                out = v * self.forcing[k] if out is None else out + v * self.forcing[k]
        return out


def coefficients(w, alpha, speed: float) -> tuple[dict, dict]:
    """Monomial values of the frame angular velocity ``w`` (3,) [rad/s], acceleration ``alpha`` (3,)
    [rad/s^2] and spin ``speed`` [rad/s]: ``(state coefficients, forcing coefficients)``."""
    wx, wy, wz = (float(v) for v in w)
    c = {"wz": wz, "alphaz": float(alpha[2]), "wz*Omega": wz * speed, "wz^2": wz * wz, "wx^2": wx * wx,
         "wy^2": wy * wy, "wx*wy": wx * wy}
    d = {"wz*wx": wz * wx, "wz*wy": wz * wy, "Omega*wx": speed * wx, "Omega*wy": speed * wy,
         "wx^2+wy^2": wx * wx + wy * wy}
    return c, d


# ------------------------------------------------------------------------------- full-DOF operators
def _lateral(model: RotorModel):
    nd = len(model.dof_names)
    idx = {name: np.arange(model.n_nodes) * nd + model.dof_names.index(name) for name in model.dof_names}
    return idx


def plane_operator(model: RotorModel, Q) -> np.ndarray:
    """``Pi(Q)``: the 2x2 matrix ``Q`` acting on the plane coordinates of every node. (n_dof, n_dof).

    The x-z plane of a node is ``(x, theta_y)`` and the y-z plane ``(y, -theta_x)`` (slopes ``dx/dz =
    theta_y``, ``dy/dz = -theta_x``); ``Q`` maps ``(p_x, p_y)`` to ``(Q00 p_x + Q01 p_y, Q10 p_x + Q11 p_y)``.
    Axial and torsion DOFs are mapped to zero.
    """
    (q00, q01), (q10, q11) = np.asarray(Q, float)
    i = _lateral(model)
    op = np.zeros((model.n_dofs, model.n_dofs))
    x, y, tx, ty = i["x"], i["y"], i["theta_x"], i["theta_y"]
    for rows, cols, v in ((x, x, q00), (x, y, q01), (y, x, q10), (y, y, q11),
                          (tx, tx, q11), (tx, ty, -q10), (ty, tx, -q01), (ty, ty, q00)):
        op[rows, cols] += v
    return op


def rotation_operator(model: RotorModel) -> np.ndarray:
    """``J``: the deflected shape turned by +90 degrees about the spin axis, ``(x, y) -> (-y, x)``."""
    return plane_operator(model, _R90)


def rigid_fields(model: RotorModel) -> dict[str, np.ndarray]:
    """Rigid-body displacement fields of the frame, as DOF vectors (n_dof,).

    ``"Tx", "Ty", "Tz"``: unit translations [m]; ``"Rx", "Ry", "Rz"``: unit rotations [rad] about the axes
    through O (displacement ``v x r``, tilts ``v``); ``"Sz"``: the axial stretch ``u_z = z`` (6-DOF only).
    Fields a 4-DOF model cannot carry (axial, torsion) are omitted.
    """
    i = _lateral(model)
    z = model.node_z
    fields = {}

    def field(**parts):
        v = np.zeros(model.n_dofs)
        for name, val in parts.items():
            v[i[name]] = val
        return v

    fields["Tx"] = field(x=1.0)
    fields["Ty"] = field(y=1.0)
    fields["Rx"] = field(y=-z, theta_x=1.0)
    fields["Ry"] = field(x=z, theta_y=1.0)
    if "z" in i:
        fields["Tz"] = field(z=1.0)
        fields["Rz"] = field(theta_z=1.0)
        fields["Sz"] = field(z=z)
    return fields


@dataclass(frozen=True)
class SecondOrderBaseTerms:
    """Moving-base terms of the full FE model, second-order form (see the module docstring).

    Attributes
    ----------
    Cz : (n_dof, n_dof) ndarray  velocity coefficient per rad/s of roll rate ``wz`` [kg/s per rad/s]
    stiffness : dict str -> (n_dof, n_dof) ndarray  per monomial of :data:`STATE_TERMS` except ``wz``
    linear_loads : dict str -> (n_dof,) ndarray  loads per unit ``a_x, a_y, (a_z)`` [m/s^2] and
        ``alpha_x, alpha_y, (alpha_z)`` [rad/s^2] (keys ``"ax"``, ``"alphax"``, ...): right-hand-side columns
    product_loads : dict str -> (n_dof,) ndarray  right-hand-side loads per monomial of :data:`FORCING_TERMS`
    """

    Cz: np.ndarray
    stiffness: dict
    linear_loads: dict
    product_loads: dict


def second_order_terms(model: RotorModel) -> SecondOrderBaseTerms:
    """The moving-base terms of an assembled FE rotor (needs ``model.M_rot``)."""
    if model.M_rot is None:
        raise ValueError(f"rotor {model.name!r} has no rotary-inertia matrix (M_rot); re-assemble it")
    M, G, Mr = model.M, model.G, model.M_rot
    J = rotation_operator(model)
    P = J @ G
    Mt = M - Mr
    stiff = {"alphaz": M @ J + G, "wz*Omega": P, "wz^2": P - M}
    for name, Q in _Q_PARTS.items():
        stiff[name] = Mt @ plane_operator(model, Q) + (P - Mr) @ plane_operator(model, _R90.T @ Q @ _R90)
    f = rigid_fields(model)
    linear = {"ax": -M @ f["Tx"], "ay": -M @ f["Ty"], "alphax": -M @ f["Rx"], "alphay": -M @ f["Ry"]}
    if "Tz" in f:
        linear.update({"az": -M @ f["Tz"], "alphaz": -M @ f["Rz"]})
    product = {
        "wz*wx": -(M @ f["Ry"] + G @ f["Rx"]),
        "wz*wy": M @ f["Rx"] - G @ f["Ry"],
        "Omega*wx": -G @ f["Rx"],
        "Omega*wy": -G @ f["Ry"],
    }
    if "Sz" in f:
        product["wx^2+wy^2"] = M @ f["Sz"]
    return SecondOrderBaseTerms(G + 2 * M @ J, stiff, linear, product)


def reduce_terms(terms: SecondOrderBaseTerms, T: np.ndarray, solve_mass) -> MovingBaseTerms:
    """Project the terms on the basis ``T`` (n_dof, r) and put them in first-order form.

    ``solve_mass(X)`` returns ``Mr^-1 X`` for the reduced mass ``Mr = T^T M T``. The state is
    ``[eta, eta']`` (2r,), as in :mod:`fmus.rotor.reduction`.
    """
    r = T.shape[1]

    def block(lower_left=None, lower_right=None):
        A = np.zeros((2 * r, 2 * r))
        if lower_left is not None:
            A[r:, :r] = -solve_mass(T.T @ lower_left @ T)
        if lower_right is not None:
            A[r:, r:] = -solve_mass(T.T @ lower_right @ T)
        return A

    state = {"wz": block(lower_right=terms.Cz)}
    state.update({k: block(lower_left=K) for k, K in terms.stiffness.items()})
    forcing = {}
    for k, load in terms.product_loads.items():
        v = np.zeros(2 * r)
        v[r:] = solve_mass(T.T @ load)
        forcing[k] = v
    return MovingBaseTerms(state, forcing)


def frame_point_kinematics(a_point, w, alpha, point_to_origin) -> np.ndarray:
    """Linear acceleration of the frame origin O from that of another frame point I (Briend eqs. 2-3).

    ``a_O = a_I + alpha x r + w x (w x r)`` with ``r = O - I`` (3,) [m] in frame axes; ``a_point`` (3,)
    [m/s^2], ``w`` (3,) [rad/s], ``alpha`` (3,) [rad/s^2]; arrays of shape (3, n) give (3, n).
    """
    r = np.asarray(point_to_origin, float)
    a_point, w, alpha = (np.asarray(v, float) for v in (a_point, w, alpha))
    if a_point.ndim == 2:
        r = r[:, None]
    return a_point + np.cross(alpha, r, axis=0) + np.cross(w, np.cross(w, r, axis=0), axis=0)
