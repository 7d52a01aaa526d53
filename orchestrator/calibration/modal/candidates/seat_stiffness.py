"""Rotational stiffness at a seat (disk hub, bearing journal): an angular spring to ground at that node.

Parameter: ``k`` [N m/rad], plausible 1e-3..1e3 times the local shaft's ``E I / L`` (``L`` the adjacent
element). Written as a new ``[[rotational_springs]]`` entry.
"""

from __future__ import annotations

import numpy as np

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Param, Target, register
from orchestrator.calibration.modal.candidates._util import raw_node, rotational_to_file


@register
class SeatStiffness(ModalCandidate):
    name = "seat_rotational_stiffness"
    changes = "rotational stiffness at a disk or bearing seat (angular spring to ground)"

    def targets(self, rf, definition):
        seen = {}
        for table in ("disks", "bearings"):
            for i, t in enumerate(rf.data.get(table, [])):
                n = raw_node(rf, definition, t)
                seen.setdefault(n, f"{table}[{i}]" + (f" {t.get('name')}" if t.get("name") else ""))
        return [Target(f"seat of {lab} (node {n})", {"node": int(n)}) for n, lab in sorted(seen.items())]

    def parameters(self, rf, definition, target):
        sh = definition.shaft
        e = min(target.data["node"], sh.length.size - 1)
        ds, di = sh.stiffness_outer_d[e], sh.inner_d[e]
        ei_l = sh.E[e] * np.pi / 64 * (ds**4 - di**4) / sh.length[e]
        return [Param("k_rot", "N m/rad", (0.1 * ei_l, ei_l), 1e-3 * ei_l, 1e3 * ei_l, True, 0.0)]

    def apply(self, rf, target, values):
        out = rf.copy()
        k = rotational_to_file(rf, values["k_rot"])
        out.data.setdefault("rotational_springs", []).append(
            {"node": target.data["node"], "stiffness": float(k)})
        j = len(out.data["rotational_springs"]) - 1
        return out, [Change(f"rotational_springs[{j}]", "absent", f"stiffness {k:.6g} at node {target.data['node']}",
                            "force x length", f"seat rotational stiffness {values['k_rot']:.4g} N m/rad")]
