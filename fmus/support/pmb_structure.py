"""The PMB rotor-stator structure of seed 000 without its rings, as a real two-plane linear rotor model.

:mod:`fmus.support.pmb_rotor` writes the system in complex coordinates ``r = x + j y``,
``phi = dx/dz + j dy/dz`` (DOFs ``z = [x_r, phi_r, x_s, phi_s, q1, q2]``)::

    M z'' + (D - j Omega G) z' + K z + sum_rings K_ring(s) z = f

Leaving out the rings and splitting ``z = z_x + j z_y``, ``f = f_x + j f_y`` gives two real planes coupled by
the gyroscopic term only::

    M z_x'' + D z_x' + Omega G z_y' + K z_x = f_x
    M z_y'' + D z_y' - Omega G z_x' + K z_y = f_y

which :func:`structure_model` puts in the first-order form of :class:`fmus.rotor.linear.LinearRotorModel`,
state ``X = [z_x, z_y, z_x', z_y']`` (4 n), ``X' = (A0 + Omega A1) X + B u``, ``y = C X`` (``D = 0``).

Sign of the tilts. ``z_x`` holds slopes ``dx/dz``, ``z_y`` slopes ``dy/dz``. A rotation ``tilt_x`` about the
x axis moves a point at height ``z`` by ``y = -tilt_x z``, a rotation ``tilt_y`` about y by ``x = +tilt_y z``:
``tilt_x = -dy/dz``, ``tilt_y = +dx/dz``, and by virtual work a moment ``Mx`` (about x) is the generalized
force ``-Mx`` on the slope ``dy/dz``, ``My`` is ``+My`` on ``dx/dz``. These are the directions of the ring
support FMU (:mod:`fmus.support.element`: inputs ``x, y, tilt_x, tilt_y`` stator minus housing, outputs
``Fx, Fy, Mx, My`` on the stator), so a ring connects one to one.

Variables (names follow :mod:`fmus.rotor.linear`; ``<ring>`` = ``<name>_ring`` for each ring of
``system.toml`` (``upper_ring``, ``lower_ring``), ``<plane>`` = the PMB planes (``upper_pmb``, ``lower_pmb``),
``<unbalance>`` = the unbalance stations of the chosen parameter set (``top``, ``bottom``)):

- inputs ``<ring>.Fx, .Fy`` [N] and ``<ring>.Mx, .My`` [N m] on the stator at the ring station;
  ``<unbalance>.Fx, .Fy`` [N] on the rotor at the unbalance station;
- outputs ``<ring>.x, .y`` [m], ``.vx, .vy`` [m/s], ``.tilt_x, .tilt_y`` [rad], ``.tilt_rate_x,
  .tilt_rate_y`` [rad/s] of the stator at the ring station (housing fixed: stator minus housing);
  ``<plane>.x, .y, .vx, .vy`` the relative deflection rotor minus stator in the PMB plane (the air-gap
  change) [m, m/s]; ``<plane>_rotor.x, .y`` the absolute rotor displacement there [m];
  ``<unbalance>.x, .y, .vx, .vy`` of the rotor at the unbalance station.

Adding the rings back as ``F = -k_ring(s) u`` on these connections gives exactly ``pmb_rotor``'s system (see
:func:`close_rings`, the frequency-domain check used by the tests).
"""

from __future__ import annotations

import numpy as np

from fmus.errors import DefinitionError
from fmus.rotor.linear import LinearRotorModel
from fmus.support.pmb_rotor import (
    PmbSystem,
    RingMount,
    Unbalance,
    damping_matrix,
    gyroscopic_matrix,
    mass_matrix,
    ring_stiffness,
    rotor_row,
    stator_row,
    stiffness_matrix,
)

RING_INPUTS = ("Fx", "Fy", "Mx", "My")
RING_OUTPUTS = ("x", "y", "tilt_x", "tilt_y", "vx", "vy", "tilt_rate_x", "tilt_rate_y")


def _plane_rows(rows: list, names: list, name: str, row: np.ndarray, plane: int) -> None:
    rows.append((plane, row))
    names.append(name)


def structure_model(system: PmbSystem, unbalances: tuple[Unbalance, ...] = (), *, description: str = ""
                    ) -> LinearRotorModel:
    """The ring-free rotor-stator structure of ``system`` as a two-plane :class:`LinearRotorModel`.

    Parameters
    ----------
    system : PmbSystem
        From :func:`fmus.support.pmb_rotor.load_system`; its ``rings`` give the connection stations only (their
        stiffness is left out), its ``planes`` the PMB planes. The stator must not be grounded.
    unbalances : tuple of Unbalance
        Stations of rotor force inputs (e.g. ``load_unbalances(...)``: ``top``, ``bottom``); the amounts are
        not used (the force is an input).
    description : str
        Stored in the model.

    Returns
    -------
    LinearRotorModel
        ``4 n`` states (``n`` = ``len(system.dofs)``, 6 with the flexible shaft), inputs and outputs as in the
        module docstring, ``D = 0``. ``metadata`` holds the station positions ``station_z_m`` [m] and the DOF
        names.
    """
    if system.fixed_stator:
        raise DefinitionError(None, "fixed_stator", "the ring connections need a free stator")
    n = len(system.dofs)
    m = mass_matrix(system)
    minv = np.linalg.inv(m)
    k, d, g = stiffness_matrix(system), damping_matrix(system), gyroscopic_matrix(system)
    z0 = np.zeros((n, n))
    eye = np.eye(2 * n)
    A0 = np.block([
        [np.zeros((2 * n, 2 * n)), eye],
        [np.block([[-minv @ k, z0], [z0, -minv @ k]]), np.block([[-minv @ d, z0], [z0, -minv @ d]])],
    ])
    A1 = np.zeros_like(A0)
    A1[2 * n : 3 * n, 3 * n :] = -minv @ g  # x plane: + Omega G z_y' on the left-hand side
    A1[3 * n :, 2 * n : 3 * n] = minv @ g  # y plane: - Omega G z_x'

    # inputs: (plane, generalized-force row over the n DOFs)
    cols, inputs = [], []
    positions = {}
    for ring in system.rings:
        t, s = stator_row(system, ring.z), stator_row(system, ring.z, slope=True)
        for leaf, plane, row in (("Fx", 0, t), ("Fy", 1, t), ("Mx", 1, -s), ("My", 0, s)):
            _plane_rows(cols, inputs, f"{ring.name}_ring.{leaf}", row, plane)
        positions[f"{ring.name}_ring"] = ring.z
    for unb in unbalances:
        r = rotor_row(system, unb.z)
        _plane_rows(cols, inputs, f"{unb.name}.Fx", r, 0)
        _plane_rows(cols, inputs, f"{unb.name}.Fy", r, 1)
        positions[unb.name] = unb.z
    if len(set(inputs)) != len(inputs):
        raise DefinitionError(None, "stations", f"duplicate station names among rings and unbalances: {inputs}")
    B = np.zeros((4 * n, len(inputs)))
    for j, (plane, row) in enumerate(cols):
        B[2 * n + plane * n : 2 * n + (plane + 1) * n, j] = minv @ row

    # outputs: (plane, row, derivative?)
    rows, outputs = [], []

    def out(name, plane, row, rate=False):
        c = np.zeros(4 * n)
        off = (2 * n if rate else 0) + plane * n
        c[off : off + n] = row
        rows.append(c)
        outputs.append(name)

    for ring in system.rings:
        t, s = stator_row(system, ring.z), stator_row(system, ring.z, slope=True)
        for rate, (a, b, c_, d_) in ((False, ("x", "y", "tilt_x", "tilt_y")),
                                     (True, ("vx", "vy", "tilt_rate_x", "tilt_rate_y"))):
            out(f"{ring.name}_ring.{a}", 0, t, rate)
            out(f"{ring.name}_ring.{b}", 1, t, rate)
            out(f"{ring.name}_ring.{c_}", 1, -s, rate)  # tilt_x = -dy/dz
            out(f"{ring.name}_ring.{d_}", 0, s, rate)  # tilt_y = +dx/dz
    for name, zp in system.planes:
        rel = rotor_row(system, zp) - stator_row(system, zp)
        out(f"{name}.x", 0, rel)
        out(f"{name}.y", 1, rel)
        out(f"{name}.vx", 0, rel, True)
        out(f"{name}.vy", 1, rel, True)
        out(f"{name}_rotor.x", 0, rotor_row(system, zp))
        out(f"{name}_rotor.y", 1, rotor_row(system, zp))
        positions[name] = zp
    for unb in unbalances:
        r = rotor_row(system, unb.z)
        out(f"{unb.name}.x", 0, r)
        out(f"{unb.name}.y", 1, r)
        out(f"{unb.name}.vx", 0, r, True)
        out(f"{unb.name}.vy", 1, r, True)
    C = np.array(rows)
    return LinearRotorModel(
        A0=A0,
        A1=A1,
        B=B,
        C=C,
        D=np.zeros((C.shape[0], B.shape[1])),
        inputs=tuple(inputs),
        outputs=tuple(outputs),
        description=description or "PMB rotor-stator structure without rings (fmus.support.pmb_structure)",
        metadata={"station_z_m": positions, "dofs": list(system.dofs), "planes": [p for p, _ in system.planes]},
    )


def load_structure_model(path, *, parameter_set: str = "design") -> LinearRotorModel:
    """:func:`structure_model` of ``system.toml`` ``path`` with the unbalance stations of ``parameter_set``."""
    from pathlib import Path

    from fmus.support.pmb_rotor import load_system, load_unbalances

    path = Path(path)
    system = load_system(path, parameter_set=parameter_set)
    unb = load_unbalances(path, parameter_set=parameter_set)
    return structure_model(system, unb, description=f"{path.parent.name}/{path.name} [{parameter_set}] "
                           "rotor-stator structure without rings (fmus.support.pmb_structure)")


def close_rings(model: LinearRotorModel, system: PmbSystem, s: complex, speed: float) -> np.ndarray:
    """Frequency response of the structure with the rings closed around it, at Laplace variable ``s``.

    Each ring feeds back ``(Fx, Fy, Mx, My) = -diag(k_t, k_t, k_r, k_r) (x, y, tilt_x, tilt_y)`` with
    ``(k_t, k_r)`` = :func:`fmus.support.pmb_rotor.ring_stiffness` (the law the ring FMU integrates in time).

    Parameters
    ----------
    model : LinearRotorModel
        From :func:`structure_model` of ``system``.
    system : PmbSystem
    s : complex
        Laplace variable [1/s].
    speed : float
        Spin speed [rad/s].

    Returns
    -------
    (p, m_ext) complex ndarray
        Transfer matrix from the non-ring inputs (``model.inputs`` without the ring forces, in order) to all
        outputs.
    """
    ring_in, ring_out, gains = [], [], []
    for ring in system.rings:
        kt, kr = ring_stiffness(ring, s)
        for leaf_in, leaf_out, kk in zip(RING_INPUTS, ("x", "y", "tilt_x", "tilt_y"), (kt, kt, kr, kr),
                                         strict=True):
            ring_in.append(model.input_index(f"{ring.name}_ring.{leaf_in}"))
            ring_out.append(model.output_index(f"{ring.name}_ring.{leaf_out}"))
            gains.append(kk)
    ext = [j for j in range(len(model.inputs)) if j not in ring_in]
    a = model.A(speed)
    g = model.C @ np.linalg.solve(s * np.eye(a.shape[0]) - a, model.B)  # (p, m)
    kfb = np.diag(gains)
    g_rr = g[np.ix_(ring_out, ring_in)]
    # u_ring = -K y_ring, y_ring = G_re u_ext + G_rr u_ring  ->  u_ring = -(I + K G_rr)^-1 K G_re u_ext
    u_ring = -np.linalg.solve(np.eye(len(gains)) + kfb @ g_rr, kfb @ g[np.ix_(ring_out, ext)])
    return g[:, ext] + g[:, ring_in] @ u_ring


def support_parameters(ring: RingMount) -> dict[str, float | int | bool]:
    """Parameter values of the ring support FMU (:mod:`fmus.support.slave`) describing ``ring``.

    Geometry [m], the Prony series at the material's reference temperature [Pa, s], the shift law and its
    constants, the fitted temperature range [K] and the damper ``temperature`` [K] (an input of the FMU,
    given as its start value). Unused Prony slots get modulus 0 and relaxation time 1 s.
    """
    from fmus.support.slave import MAX_TERMS
    from fmus.support.temperature import WLFShift

    mat, geo = ring.support.material, ring.support.geometry
    prony = mat.prony
    if prony.n_terms > MAX_TERMS:
        raise DefinitionError(None, f"rings.{ring.name}", f"{prony.n_terms} Prony terms, the FMU takes {MAX_TERMS}")
    out: dict[str, float | int | bool] = {
        "outer_diameter": geo.outer_diameter,
        "inner_diameter": geo.inner_diameter,
        "height": geo.height,
        "equilibrium_modulus": float(prony.equilibrium_modulus),
    }
    for i in range(MAX_TERMS):
        on = i < prony.n_terms
        out[f"modulus_{i + 1}"] = float(prony.moduli[i]) if on else 0.0
        out[f"relaxation_time_{i + 1}"] = float(prony.relaxation_times[i]) if on else 1.0
    out["reference_temperature"] = float(mat.reference_temperature)
    if mat.glass_transition_temperature is None:
        raise DefinitionError(None, f"rings.{ring.name}", "the support FMU needs the material's glass transition")
    out["glass_transition_temperature"] = float(mat.glass_transition_temperature)
    out["kinetic_factor"] = bool(mat.use_kinetic_factor)
    if isinstance(mat.shift, WLFShift):
        out.update(shift_law=0, wlf_c1=float(mat.shift.c1), wlf_c2=float(mat.shift.c2))
    else:
        out.update(shift_law=1, activation_energy=float(mat.shift.activation_energy))
    if mat.temperature_range is None:
        raise DefinitionError(None, f"rings.{ring.name}", "the support FMU needs the material's temperature range")
    lo, hi = mat.temperature_range
    out.update(temperature_min=float(lo), temperature_max=float(hi), temperature=float(ring.temperature))
    return out


__all__ = ["structure_model", "load_structure_model", "close_rings", "support_parameters", "RING_INPUTS",
           "RING_OUTPUTS"]
