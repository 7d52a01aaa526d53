"""Changes to a linear rotor model that calibration may find missing: pedestals, added masses, damping.

Each is *dormant* by default (a pedestal of zero mass is rigid, an added mass of zero is absent, a damping
scale of one changes nothing), so a rotor FMU can carry them as ordinary parameters and an ``.ssv`` file can
switch them on. All act on the first-order model ``x' = (A0 + Omega A1) x + B u, y = C x + D u`` of
:mod:`fmus.rotor.linear` and keep its input and output names.

Pedestal (housing, substructure) under the bearing at station ``s``: a mass ``m_h`` on a spring and damper
to ground, ``m_h x_h'' + c_h x_h' + k_h x_h = -F_s`` (the bearing force ``F_s`` on the rotor reacts on the
housing), with ``k_h = m_h (2 pi f_h)^2`` and ``c_h = 2 zeta_h m_h 2 pi f_h``. Displacement and velocity
outputs of the stations mounted on that housing become relative to it: the actuator then sees the true air
gap and the sensor what it measures on the rig. The stations on a housing are the ones whose nearest force
station is ``s`` (by the ``station_positions_from_cg_m`` metadata of the model; without positions, only
``s`` itself).

Added mass ``m`` at a station with a force input and a velocity output: the inertia force ``-m a_s`` with
``a_s = c_v x'`` gives ``(I + m b_s c_v) x' = A x + B u``, inverted in closed form (Sherman-Morrison).

Modal damping scale: in a model in modal form ``x = [q, q']`` the block ``A0[n:, n:]`` (``-2 zeta omega``
per mode) is multiplied by the factor.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from fmus.rotor.linear import LinearRotorModel

PEDESTAL_KEYS = ("mass", "frequency_hz", "damping_ratio")
PEDESTAL_DEFAULTS = {"mass": 0.0, "frequency_hz": 100.0, "damping_ratio": 0.05}


def force_stations(model: LinearRotorModel) -> list[str]:
    """Stations with a force input, in input order (``AMB_DE.Fx`` -> ``AMB_DE``)."""
    return list(dict.fromkeys(name.rsplit(".", 1)[0] for name in model.inputs
                              if name.rsplit(".", 1)[-1] in ("Fx", "Fy")))


def mass_stations(model: LinearRotorModel) -> list[str]:
    """Stations that have both a force input and a velocity output in x: where a point mass can sit."""
    return [s for s in force_stations(model) if f"{s}.Fx" in model.inputs and f"{s}.vx" in model.outputs]


def is_modal_form(model: LinearRotorModel) -> bool:
    """True if ``A0 = [[0, I], [*, *]]`` (states are modal displacements then velocities)."""
    n2 = model.n_states
    if n2 % 2:
        return False
    n = n2 // 2
    return bool(np.allclose(model.A0[:n, :n], 0) and np.allclose(model.A0[:n, n:], np.eye(n)))


def pedestal_groups(model: LinearRotorModel) -> dict[str, list[str]]:
    """Force station -> stations mounted on its housing (nearest force station by axial position)."""
    stations = list(dict.fromkeys(name.rsplit(".", 1)[0] for name in model.outputs))
    forces = force_stations(model)
    pos = model.metadata.get("station_positions_from_cg_m") or {}
    groups = {s: [s] if s in stations else [] for s in forces}
    if not pos or not all(s in pos for s in forces):
        return groups
    for st in stations:
        if st in forces or st not in pos:
            continue
        nearest = min(forces, key=lambda s: abs(pos[s] - pos[st]))
        groups[nearest].append(st)
    return groups


def add_pedestal(model: LinearRotorModel, station: str, *, mass: float, frequency_hz: float,
                 damping_ratio: float, mounted: list[str]) -> LinearRotorModel:
    """Model with a pedestal under ``station`` (2 states per lateral direction with a force input there).

    Parameters
    ----------
    mass : float
        Pedestal modal mass [kg]; 0 returns ``model`` unchanged.
    frequency_hz : float
        Pedestal natural frequency [Hz] (on its own, without the rotor).
    damping_ratio : float
        Pedestal damping ratio [1].
    mounted : list of str
        Stations whose outputs become relative to the pedestal.
    """
    if mass <= 0.0:
        return model
    if frequency_hz <= 0.0 or damping_ratio < 0.0:
        raise ValueError(f"pedestal at {station}: frequency_hz must be > 0 and damping_ratio >= 0")
    wn = 2 * np.pi * frequency_hz
    A0, A1, B, C, D = model.A0, model.A1, model.B, model.C, model.D
    for axis in ("x", "y"):
        force = f"{station}.F{axis}"
        if force not in model.inputs:
            continue
        j = model.inputs.index(force)
        n = A0.shape[0]
        A0 = np.block([[A0, np.zeros((n, 2))], [np.zeros((2, n)),
                                                 np.array([[0.0, 1.0], [-wn ** 2, -2 * damping_ratio * wn]])]])
        A1 = np.block([[A1, np.zeros((n, 2))], [np.zeros((2, n + 2))]])
        B = np.vstack([B, np.zeros((2, B.shape[1]))])
        B[n + 1, j] = -1.0 / mass
        C = np.hstack([C, np.zeros((C.shape[0], 2))])
        for st in mounted:
            for leaf, col in ((axis, n), (f"v{axis}", n + 1)):
                name = f"{st}.{leaf}"
                if name in model.outputs:
                    C[model.outputs.index(name), col] -= 1.0
    # The pedestal's own states are not moved by the frame's rotation (its base loads are neglected).
    base = model.base.padded(A0.shape[0]) if model.base is not None else None
    return replace(model, A0=A0, A1=A1, B=B, C=C, D=D, base=base,
                   description=f"{model.description} + pedestal at {station}")


def add_point_mass(model: LinearRotorModel, station: str, mass: float) -> LinearRotorModel:
    """Model with a point mass ``mass`` [kg] at ``station`` (in every lateral direction it has)."""
    if mass == 0.0:
        return model
    A0, A1, B, base = model.A0, model.A1, model.B, model.base
    for axis in ("x", "y"):
        fin, vout = f"{station}.F{axis}", f"{station}.v{axis}"
        if fin not in model.inputs or vout not in model.outputs:
            continue
        b = B[:, model.inputs.index(fin)]
        c = model.C[model.outputs.index(vout)]
        denom = 1.0 + mass * float(c @ b)
        if denom <= 0:
            raise ValueError(f"added mass {mass} kg at {station} makes the mass matrix singular")
        Minv = np.eye(len(b)) - mass * np.outer(b, c) / denom
        A0, A1, B = Minv @ A0, Minv @ A1, Minv @ B
        base = base.premultiplied(Minv) if base is not None else None
    return replace(model, A0=A0, A1=A1, B=B, base=base, description=f"{model.description} + {mass:g} kg at {station}")


def scale_modal_damping(model: LinearRotorModel, factor: float) -> LinearRotorModel:
    """Model with the modal damping block multiplied by ``factor`` (model must be in modal form)."""
    if factor == 1.0:
        return model
    if not is_modal_form(model):
        raise ValueError("modal damping scale needs a model in modal form [q, q']")
    n = model.n_states // 2
    A0 = model.A0.copy()
    A0[n:, n:] *= factor
    return replace(model, A0=A0)


def modification_parameters(model: LinearRotorModel) -> dict[str, float]:
    """Every dormant modification parameter this model supports, with its neutral value."""
    params: dict[str, float] = {}
    for s in force_stations(model):
        for key in PEDESTAL_KEYS:
            params[f"pedestal.{s}.{key}"] = PEDESTAL_DEFAULTS[key]
    for s in mass_stations(model):
        params[f"added_mass.{s}"] = 0.0
    if is_modal_form(model):
        params["modal_damping_scale"] = 1.0
    return params


def apply_modifications(model: LinearRotorModel, values: Mapping[str, float]) -> LinearRotorModel:
    """Apply the modification parameters ``values`` (names of :func:`modification_parameters`)."""
    unknown = set(values) - set(modification_parameters(model))
    if unknown:
        raise KeyError(f"unknown rotor modification parameter(s): {', '.join(sorted(unknown))}")
    params = {**modification_parameters(model), **values}
    out = scale_modal_damping(model, float(params.get("modal_damping_scale", 1.0)))
    for s in mass_stations(model):
        out = add_point_mass(out, s, float(params[f"added_mass.{s}"]))
    groups = pedestal_groups(model)
    for s in force_stations(model):
        out = add_pedestal(out, s, mass=float(params[f"pedestal.{s}.mass"]),
                           frequency_hz=float(params[f"pedestal.{s}.frequency_hz"]),
                           damping_ratio=float(params[f"pedestal.{s}.damping_ratio"]), mounted=groups[s])
    return out
