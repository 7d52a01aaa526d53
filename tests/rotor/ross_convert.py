"""Test helper: a ROSS 2.x example rotor as this package's :class:`RotorModel`.

The shaft and disk matrices are ROSS's own (assembled without the bearings, DOFs reordered from ROSS's
``[x, y, z, alpha, beta, theta]`` to ``[x, y, theta_x, theta_y, z, theta_z]``); every bearing and seal
becomes a :class:`Connection` over its tabulated speeds (linear interpolation here, where ROSS uses a
spline: the two agree at the table points). Used to run the package's solvers on ROSS's examples.
"""

import numpy as np

from fmus.rotor.assembly import RotorModel
from fmus.rotor.elements import Connection

ROSS_TO_OURS = np.array([0, 1, 3, 4, 2, 5])  # our DOF k is ROSS's DOF ROSS_TO_OURS[k]


def from_ross(rotor) -> RotorModel:
    """RotorModel of a 6-DOF ROSS rotor (bearings with added mass are refused)."""
    import ross as rs

    bare = rs.Rotor(rotor.shaft_elements, rotor.disk_elements, [])
    n_nodes = len(bare.nodes_pos)
    perm = (np.arange(n_nodes)[:, None] * 6 + ROSS_TO_OURS[None, :]).ravel()
    sel = np.ix_(perm, perm)
    M, K, G = bare.M(0.0)[sel], bare.K(0.0)[sel], bare.G()[sel]
    cons = []
    for b in rotor.bearing_elements:
        if b.n_link is not None:
            raise ValueError("linked bearings not converted")
        for name in ("mxx", "myy", "mxy", "myx"):
            if np.any(np.asarray(getattr(b, name)) != 0):
                raise ValueError(f"bearing on node {b.n} has added mass {name}")
        f = np.atleast_1d(np.asarray(b.frequency if b.frequency is not None else [0.0], float))
        s = f.size

        def tab(name, b=b, s=s):
            return np.broadcast_to(np.atleast_1d(np.asarray(getattr(b, name), float)), (s,))

        Kb = np.stack([np.stack([tab("kxx"), tab("kxy")], -1), np.stack([tab("kyx"), tab("kyy")], -1)], -2)
        Cb = np.stack([np.stack([tab("cxx"), tab("cxy")], -1), np.stack([tab("cyx"), tab("cyy")], -1)], -2)
        cons.append(Connection(int(b.n), ("x", "y"), Kb, Cb, f, None, "bearing", str(b.tag)))
        kz, cz = tab("kzz"), tab("czz")
        if np.any(kz) or np.any(cz):
            cons.append(Connection(int(b.n), ("z",), kz[:, None, None], cz[:, None, None], f, None, "bearing"))
    names = ("x", "y", "theta_x", "theta_y", "z", "theta_z")
    C0 = np.zeros_like(M)
    varying = tuple(c for c in cons if c.speed_dependent)
    model = RotorModel(np.asarray(bare.nodes_pos, float), names, M, G, K, C0, varying, {}, "ross")
    from fmus.rotor.assembly import _add_connection

    for c in cons:
        if not c.speed_dependent:
            _add_connection(K, C0, model, c, c.stiffness[0], c.damping[0])
    return model
