"""Bending stiffness of one shaft section: laminated stacks, shrink fits, sleeves (a factor on ``E I``).

The section's ``stiffness_diameter`` is set so that its second moment of area is ``factor`` times the
nominal one. Plausible range: a laminated or sleeved section (``stiffness_diameter`` below the outer diameter)
lies between its core and its full section (factor up to ``I(full) / I(core)``); a plain section 0.5..1.5.
The stiffness diameter also sets the shear and axial area (stated in the change note).
"""

from __future__ import annotations

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Param, Target, register
from orchestrator.calibration.modal.candidates._util import fmt


@register
class SectionStiffness(ModalCandidate):
    name = "section_stiffness"
    changes = "bending stiffness E I of one shaft section (its stiffness_diameter)"

    def targets(self, rf, definition):
        out = []
        for i, s in enumerate(rf.data.get("shaft", [])):
            if isinstance(s.get("outer_diameter"), list) or isinstance(s.get("inner_diameter"), list):
                continue  # a tapered section has no stiffness_diameter to update
            label = f"shaft[{i}]" + (f" {s['name']}" if s.get("name") else "")
            out.append(Target(label, {"index": i}))
        return out

    @staticmethod
    def _diams(rf, i):
        s = rf.data["shaft"][i]
        do = float(s["outer_diameter"])
        di = float(s.get("inner_diameter", 0.0))
        ds = float(s.get("stiffness_diameter", do))
        return do, di, ds

    def parameters(self, rf, definition, target):
        do, di, ds = self._diams(rf, target.data["index"])
        if ds < do:
            upper = 1.05 * (do**4 - di**4) / (ds**4 - di**4)
            return [Param("stiffness_factor", "-", (1.0, min(2.0, upper)), 0.5, max(upper, 1.5), True, 1.0)]
        return [Param("stiffness_factor", "-", (1.0, 1.2, 0.8), 0.5, 1.5, True, 1.0)]

    def apply(self, rf, target, values):
        i = target.data["index"]
        f = values["stiffness_factor"]
        do, di, ds = self._diams(rf, i)
        new = float((f * (ds**4 - di**4) + di**4) ** 0.25)
        out = rf.copy()
        out.data["shaft"][i]["stiffness_diameter"] = new
        note = (f"bending stiffness x {f:.4g} (second moment of area; shear and axial area follow the stiffness "
                f"diameter)")
        before = rf.data["shaft"][i].get("stiffness_diameter", do)
        return out, [Change(f"shaft[{i}].stiffness_diameter", fmt(float(before)), fmt(new), "length", note)]
