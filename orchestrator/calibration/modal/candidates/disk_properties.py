"""Mass and inertia of one disk (a factor on its mass, ``Id`` and ``Ip`` together), 0.5..1.5 plausible.

A disk given by geometry is rewritten with explicit ``mass``, ``Id``, ``Ip`` (the values the loader computed,
times the factor).
"""

from __future__ import annotations

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Param, Target, register
from orchestrator.calibration.modal.candidates._util import fmt


@register
class DiskProperties(ModalCandidate):
    name = "disk_mass_inertia"
    changes = "mass and inertia of one disk (one factor on mass, Id, Ip)"

    def targets(self, rf, definition):
        return [Target(f"disks[{i}]" + (f" {d.get('name')}" if d.get("name") else ""), {"index": i})
                for i, d in enumerate(rf.data.get("disks", []))]

    def parameters(self, rf, definition, target):
        return [Param("mass_factor", "-", (1.0, 1.2, 0.8), 0.5, 1.5, True, 1.0)]

    def apply(self, rf, target, values):
        i, f = target.data["index"], values["mass_factor"]
        out = rf.copy()
        t = out.data["disks"][i]
        if "mass" not in t:
            d = rf.definition().disks[i]
            for k in ("outer_diameter", "inner_diameter", "thickness", "material"):
                t.pop(k, None)
            t.update(mass=d.mass / rf.mass, Id=d.Id / (rf.mass * rf.length**2), Ip=d.Ip / (rf.mass * rf.length**2))
        before = {k: float(t[k]) for k in ("mass", "Id", "Ip")}
        for k in before:
            t[k] = before[k] * f
        return out, [Change(f"disks[{i}].{k}", fmt(before[k]), fmt(t[k]), "mass" if k == "mass" else "inertia",
                            f"disk mass and inertia x {f:.4g}") for k in before]
