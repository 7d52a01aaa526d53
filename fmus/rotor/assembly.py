"""Global FE rotor matrices ``M, C(Omega), G, K(Omega)`` and the DOF map.

Global DOF index of ``(node, dof)`` is ``node * n_node_dofs + k`` with ``k`` the position of ``dof`` in
:data:`fmus.rotor.timoshenko.LATERAL_DOFS` (+ ``AXIAL_TORSION_DOFS`` in 6-DOF models). Nodes are numbered
from 0 at the drive end (``z = 0``); shaft element ``e`` joins nodes ``e`` and ``e + 1``. Conventions of
frames and signs are those of :mod:`fmus.rotor.timoshenko`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fmus.rotor.elements import Connection
from fmus.rotor.timoshenko import AXIAL_TORSION_DOFS, LATERAL_DOFS, element_matrices


@dataclass(frozen=True)
class ShaftElements:
    """Shaft elements as arrays of shape (n,): lengths, diameters [m] and material [Pa, kg/m^3, -].

    ``outer_d`` and ``inner_d`` are the diameters at each element's left (drive-end) node; ``outer_d_right``
    and ``inner_d_right`` (optional) those at its right node: elements whose ends differ are linearly
    tapered (:mod:`fmus.rotor.tapered`), the others use the uniform element. A tapered element uses
    its outer diameter for mass and stiffness alike (``stiffness_outer_d`` applies to uniform elements).

    ``rayleigh_alpha`` [1/s] and ``rayleigh_beta`` [s] (optional, per element): proportional damping
    ``C_e = alpha M_e + beta K_e`` of the element, acting in the fixed frame (material or structural damping of
    a non-rotating shaft; the circulatory, speed-proportional part of rotating internal damping is not
    modelled).
    """

    length: np.ndarray
    outer_d: np.ndarray
    inner_d: np.ndarray
    E: np.ndarray
    G: np.ndarray
    density: np.ndarray
    poisson: np.ndarray
    stiffness_outer_d: np.ndarray
    rayleigh_alpha: np.ndarray | None = None
    rayleigh_beta: np.ndarray | None = None
    outer_d_right: np.ndarray | None = None
    inner_d_right: np.ndarray | None = None

    def tapered(self) -> np.ndarray:
        """Boolean mask (n,) of the elements whose two ends differ."""
        t = np.zeros(self.length.size, bool)
        if self.outer_d_right is not None:
            t |= np.asarray(self.outer_d_right, float) != np.asarray(self.outer_d, float)
        if self.inner_d_right is not None:
            t |= np.asarray(self.inner_d_right, float) != np.asarray(self.inner_d, float)
        return t


@dataclass(frozen=True)
class RotorModel:
    """An assembled FE rotor; ``matrices(speed)`` gives the speed-dependent global matrices.

    Attributes
    ----------
    node_z : (n_nodes,) ndarray
        Axial node positions [m].
    dof_names : tuple of str
        DOF names of one node, in order.
    M, G, K0, C0 : (n, n) ndarray
        Mass, gyroscopic (per rad/s), speed-independent stiffness and damping.
    connections : tuple of Connection
        Speed-dependent connections, added in :meth:`matrices` (constant ones are already in K0, C0).
    stations : dict
        Station name -> node index.
    M_rot : (n, n) ndarray or None
        The diametral (rotary) share of ``M`` [kg m^2 on tilts]: what the moving-base terms need to tell
        rotary from translational inertia (:mod:`fmus.rotor.moving_base`).
    magnetic_bearings : tuple of MagneticBearing
        Active magnetic bearings (:mod:`fmus.rotor.magnetic_bearing`). Their controller states are extra
        massless coordinates after the node DOFs (``n_dofs`` counts them; ``n_node_dofs`` does not): ``M``
        is then singular and the model is solved in full (modes, Campbell), not reduced.
    """

    node_z: np.ndarray
    dof_names: tuple[str, ...]
    M: np.ndarray
    G: np.ndarray
    K0: np.ndarray
    C0: np.ndarray
    connections: tuple[Connection, ...] = ()
    stations: dict = field(default_factory=dict)
    name: str = ""
    M_rot: np.ndarray | None = None
    magnetic_bearings: tuple = ()

    @property
    def n_nodes(self) -> int:
        return self.node_z.size

    @property
    def n_node_dofs(self) -> int:
        """Number of mechanical (node) DOFs; the controller states of magnetic bearings follow them."""
        return self.n_nodes * len(self.dof_names)

    @property
    def n_controller_states(self) -> int:
        return self.n_dofs - self.n_node_dofs

    @property
    def n_dofs(self) -> int:
        return self.M.shape[0]

    def dof(self, node: int, name: str) -> int:
        """Global index of DOF ``name`` of ``node``."""
        return node * len(self.dof_names) + self.dof_names.index(name)

    def station_node(self, station: str) -> int:
        try:
            return self.stations[station]
        except KeyError:
            raise KeyError(
                f"rotor has no station {station!r}; stations: {', '.join(self.stations)}"
            ) from None

    def matrices(self, speed: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(M, C, G, K)`` at spin speed ``speed`` [rad/s]; each (n, n). ``G`` is per rad/s."""
        if not self.connections:
            return self.M, self.C0, self.G, self.K0
        K, C = self.K0.copy(), self.C0.copy()
        for con in self.connections:
            k, c = con.coefficients(speed)
            _add_connection(K, C, self, con, k, c)
        return self.M, C, self.G, K

    @property
    def speed_dependent(self) -> bool:
        return bool(self.connections)


def _connection_indices(model_dof, con: Connection):
    i1 = np.array([model_dof(con.node, d) for d in con.dofs])
    i2 = None if con.node2 is None else np.array([model_dof(con.node2, d) for d in con.dofs])
    return i1, i2


def _add_connection(K, C, model, con, k, c):
    i1, i2 = _connection_indices(model.dof, con)
    for A, a in ((K, k), (C, c)):
        A[np.ix_(i1, i1)] += a
        if i2 is not None:
            A[np.ix_(i2, i2)] += a
            A[np.ix_(i1, i2)] -= a
            A[np.ix_(i2, i1)] -= a


def assemble(
    shaft: ShaftElements,
    *,
    disks=(),
    point_masses=(),
    connections=(),
    magnetic_bearings=(),
    stations=None,
    six_dof=False,
    shear=True,
    rotary_inertia=True,
    name="",
) -> RotorModel:
    """Assemble the global matrices of a shaft line with attachments.

    Parameters
    ----------
    shaft : ShaftElements
        The ``n`` shaft elements, drive end first.
    disks, point_masses, connections : sequences of Disk, PointMass, Connection
    magnetic_bearings : sequence of MagneticBearing
        Their controller states are appended as massless coordinates (:func:`fmus.rotor.magnetic_bearing.augment`).
    stations : dict, optional
        Station name -> node index.
    six_dof : bool, keyword-only
        Add axial and torsion DOFs (6 per node) instead of the 4 lateral ones.
    shear, rotary_inertia : bool, keyword-only
        Timoshenko effects of the shaft elements.

    Returns
    -------
    RotorModel
    """
    names = LATERAL_DOFS + (AXIAL_TORSION_DOFS if six_dof else ())
    nd = len(names)
    n_el = shaft.length.size
    n_nodes = n_el + 1
    Me, Ge, Ke = element_matrices(
        shaft.length,
        shaft.outer_d,
        shaft.inner_d,
        shaft.E,
        shaft.G,
        shaft.density,
        shaft.poisson,
        shear=shear,
        rotary_inertia=rotary_inertia,
        axial_torsion=six_dof,
        stiffness_outer_d=shaft.stiffness_outer_d,
    )
    tap = np.flatnonzero(shaft.tapered())
    if tap.size:
        from fmus.rotor.tapered import tapered_element_matrices  # noqa: PLC0415 - only for tapered shafts

        def right(a, default):
            return np.asarray(default if a is None else a, float)[tap]

        Me[tap], Ge[tap], Ke[tap] = tapered_element_matrices(
            shaft.length[tap],
            np.asarray(shaft.outer_d, float)[tap],
            right(shaft.outer_d_right, shaft.outer_d),
            np.asarray(shaft.inner_d, float)[tap],
            right(shaft.inner_d_right, shaft.inner_d),
            *(np.broadcast_to(np.asarray(v, float), (n_el,))[tap] for v in (shaft.E, shaft.G, shaft.density,
                                                                           shaft.poisson)),
            shear=shear,
            rotary_inertia=rotary_inertia,
            axial_torsion=six_dof,
        )
    n = n_nodes * nd
    idx = np.arange(n_el)[:, None] * nd + np.arange(2 * nd)[None, :]
    rows, cols = idx[:, :, None], idx[:, None, :]
    M, G, K, C = (np.zeros((n, n)) for _ in range(4))
    np.add.at(M, (rows, cols), Me)
    np.add.at(G, (rows, cols), Ge)
    np.add.at(K, (rows, cols), Ke)
    if shaft.rayleigh_alpha is not None or shaft.rayleigh_beta is not None:
        a = np.zeros(n_el) if shaft.rayleigh_alpha is None else np.asarray(shaft.rayleigh_alpha, float)
        b = np.zeros(n_el) if shaft.rayleigh_beta is None else np.asarray(shaft.rayleigh_beta, float)
        np.add.at(C, (rows, cols), a[:, None, None] * Me + b[:, None, None] * Ke)
    node_z = np.concatenate([[0.0], np.cumsum(shaft.length)])
    model = RotorModel(node_z, names, M, G, K, C, (), dict(stations or {}), name)
    # The shaft's gyroscopic matrix is twice its rotary inertia turned by 90 degrees (timoshenko.py), so
    # J G / 2 is that rotary inertia; disks add Id below.
    from fmus.rotor.moving_base import rotation_operator  # noqa: PLC0415 - moving_base imports this module

    M_rot = 0.5 * rotation_operator(model) @ G if rotary_inertia else np.zeros_like(M)
    for d in disks:
        _check_node(d.node, n_nodes, "disk")
        b = d.node * nd
        M[b, b] += d.mass
        M[b + 1, b + 1] += d.mass
        M[b + 2, b + 2] += d.Id
        M[b + 3, b + 3] += d.Id
        M_rot[b + 2, b + 2] += d.Id
        M_rot[b + 3, b + 3] += d.Id
        # Disk gyroscopics, see the sign derivation in fmus.rotor.timoshenko.
        G[b + 2, b + 3] += d.Ip
        G[b + 3, b + 2] -= d.Ip
        if six_dof:
            M[b + 4, b + 4] += d.mass
            M[b + 5, b + 5] += d.Ip
    for p in point_masses:
        _check_node(p.node, n_nodes, "point mass")
        b = p.node * nd
        for k in (0, 1) + ((4,) if six_dof else ()):
            M[b + k, b + k] += p.mass
    varying = []
    for con in connections:
        for nd_ in (con.node, con.node2):
            if nd_ is not None:
                _check_node(nd_, n_nodes, con.kind)
        for d in con.dofs:
            if d not in names:
                raise ValueError(f"{con.kind} {con.name!r} uses DOF {d!r}, not in this model's DOFs {names}")
        if con.speed_dependent:
            varying.append(con)
        else:
            _add_connection(K, C, model, con, con.stiffness[0], con.damping[0])
    if magnetic_bearings:
        from fmus.rotor.magnetic_bearing import augment  # noqa: PLC0415 - only for rotors with AMBs

        for amb in magnetic_bearings:
            _check_node(amb.node, n_nodes, "magnetic bearing")
            M, C, K = augment(M, C, K, model.dof(amb.node, "x"), model.dof(amb.node, "y"), amb)
        N = M.shape[0]
        G = np.pad(G, (0, N - n))  # controller states: no gyroscopic, no rotary inertia
        M_rot = np.pad(M_rot, (0, N - n))
    return RotorModel(node_z, names, M, G, K, C, tuple(varying), dict(stations or {}), name, M_rot,
                      tuple(magnetic_bearings))


def _check_node(node, n_nodes, what):
    if not 0 <= node < n_nodes:
        raise ValueError(f"{what} on node {node}, but the rotor has nodes 0..{n_nodes - 1}")
