"""What the modes/Campbell commands state about how a rotor file was analysed (text and JSON).

Speed tables (how each speed-dependent element is interpolated and extrapolated), magnetic bearings (their
controller states are part of the solved system) and the rule by which overdamped pairs are not modes.
"""

from __future__ import annotations

from fmus.rotor.definition import RotorDefinition
from fmus.rotor.modal import OVERDAMPED_ZETA

OVERDAMPED_RULE = (f"complex pairs with damping ratio > {OVERDAMPED_ZETA} (about to split into two real "
                   "eigenvalues, no oscillation) are not modes")


def analysis_notes(definition) -> tuple[dict, list[str]]:
    """``(json_fields, text_lines)`` describing a loaded rotor definition (empty for modal files)."""
    if not isinstance(definition, RotorDefinition):
        return {"speed_tables": [], "magnetic_bearings": []}, []
    tables = [c.table_summary() for c in definition.connections if c.speed_dependent]
    ambs = [
        {"name": a.name, "node": a.node, "controller_states": 2 * a.n_states,
         "numerator": list(a.numerator), "denominator": list(a.denominator),
         "ideal_derivative_gain": a.derivative_gain}
        for a in definition.magnetic_bearings
    ]
    lines = []
    for t in tables:
        lo, hi = t["speed_range_rpm"]
        label = f"{t['element']}" + (f" '{t['name']}'" if t["name"] else "")
        lines.append(f"  speed table {label}: {t['n_speeds']} speeds {lo:g}..{hi:g} rpm, {t['interpolation']} "
                     f"interpolation, {t['extrapolation']} outside")
    for a in ambs:
        label = f"'{a['name']}'" if a["name"] else f"on node {a['node']}"
        lines.append(f"  magnetic bearing {label}: {a['controller_states']} controller states in the solved "
                     "system (exact, frequency-dependent)")
    return {"speed_tables": tables, "magnetic_bearings": ambs}, lines
