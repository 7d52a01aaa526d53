"""Bending stiffness of the laminated stacks / sleeves, all together: one fraction between core and full.

The sections a rotor file declares with ``stiffness_diameter`` below their ``outer_diameter`` (laminated rotor
and bearing stacks, shrink-fitted sleeves: mass of the outer diameter, bending of the core) are one kind of
construction, so one effect: their second moment of area becomes ``I_core + s (I_full - I_core)``, the same
fraction ``s`` for each. ``s = 0`` is the file's core-only assumption, ``s = 1`` the full section; plausible
0..1.1 (a stack cannot be much stiffer than solid steel of its diameter).
"""

from __future__ import annotations

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Param, Target, register
from orchestrator.calibration.modal.candidates._util import fmt


def stack_sections(rf) -> list[int]:
    out = []
    for i, s in enumerate(rf.data.get("shaft", [])):
        if "stiffness_diameter" in s and float(s["stiffness_diameter"]) < float(s["outer_diameter"]):
            out.append(i)
    return out


@register
class StackStiffness(ModalCandidate):
    name = "stack_stiffness"
    changes = "bending stiffness of all laminated/sleeved sections (one fraction between core and full)"

    def targets(self, rf, definition):
        idx = stack_sections(rf)
        if not idx:
            return []
        return [Target(f"{len(idx)} sections with stiffness_diameter < outer_diameter", {"sections": idx})]

    def parameters(self, rf, definition, target):
        return [Param("full_section_fraction", "-", (0.5, 0.2, 0.9), 0.0, 1.1, False, 0.0)]

    def apply(self, rf, target, values):
        s = values["full_section_fraction"]
        out = rf.copy()
        ch = []
        for i in target.data["sections"]:
            t = rf.data["shaft"][i]
            do, di, dc = float(t["outer_diameter"]), float(t.get("inner_diameter", 0.0)), float(t["stiffness_diameter"])
            i_core, i_full = dc**4 - di**4, do**4 - di**4
            new = float((i_core + s * (i_full - i_core) + di**4) ** 0.25)
            out.data["shaft"][i]["stiffness_diameter"] = new
            ch.append(Change(f"shaft[{i}].stiffness_diameter", fmt(dc), fmt(new), "length",
                             f"stack stiffness: fraction {s:.3g} of the way from core to full section"))
        return out, ch
