"""Young's modulus of one material (shear modulus scaled with it: Poisson's ratio kept), 0.7..1.3 plausible."""

from __future__ import annotations

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Param, Target, register
from orchestrator.calibration.modal.candidates._util import fmt


@register
class YoungsModulus(ModalCandidate):
    name = "youngs_modulus"
    changes = "Young's modulus of one material"

    def targets(self, rf, definition):
        used = {s.get("material") for s in rf.data.get("shaft", [])}
        return [Target(f"materials[{i}] {m['name']}", {"index": i})
                for i, m in enumerate(rf.data.get("materials", [])) if m.get("name") in used]

    def parameters(self, rf, definition, target):
        return [Param("modulus_factor", "-", (1.0, 1.1, 0.9), 0.7, 1.3, True, 1.0)]

    def apply(self, rf, target, values):
        i, f = target.data["index"], values["modulus_factor"]
        out = rf.copy()
        t = out.data["materials"][i]
        ch = []
        for k in ("youngs_modulus", "shear_modulus"):
            if k in t:
                before = float(t[k])
                t[k] = before * f
                ch.append(Change(f"materials[{i}].{k}", fmt(before), fmt(t[k]), "Pa", f"x {f:.4g}"))
        return out, ch
