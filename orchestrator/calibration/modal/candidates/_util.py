"""Helpers shared by the candidates: nodes of raw tables, unit conversions, bounded values."""

from __future__ import annotations

import numpy as np


def raw_node(rf, definition, table: dict, key="node", pos_key="position") -> int | None:
    """Node index of a raw table's ``node`` or ``position`` (file units)."""
    if key in table:
        return int(table[key])
    if pos_key in table:
        z = float(table[pos_key]) * rf.length
        return int(np.argmin(np.abs(definition.node_z - z)))
    return None


def set_node(table: dict, node: int, key="node", pos_key="position") -> None:
    table.pop(pos_key, None)
    table[key] = int(node)


def stiffness_to_file(rf, k_si: float) -> float:
    """N/m -> the file's force/length."""
    return k_si * rf.length / rf.force


def rotational_to_file(rf, k_si: float) -> float:
    """N m/rad -> the file's force x length."""
    return k_si / (rf.force * rf.length)


def rotor_mass(definition) -> float:
    """Shaft plus disks plus point masses [kg]."""
    sh = definition.shaft
    m = float(np.sum(sh.density * np.pi / 4 * (sh.outer_d**2 - sh.inner_d**2) * sh.length))
    return m + sum(d.mass for d in definition.disks) + sum(p.mass for p in definition.point_masses)


def scale(v, f):
    """A number or a list of numbers times ``f``."""
    if isinstance(v, list):
        return [float(x) * f for x in v]
    return float(v) * f


def fmt(v):
    if isinstance(v, list):
        return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"
    return f"{v:.6g}" if isinstance(v, float) else str(v)
