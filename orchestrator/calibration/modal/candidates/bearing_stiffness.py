"""Stiffness of one bearing or support (a factor on all its stiffness coefficients), 0.05..20 plausible."""

from __future__ import annotations

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Param, Target, register
from orchestrator.calibration.modal.candidates._util import fmt, scale

K_KEYS = ("kxx", "kxy", "kyx", "kyy")


def bearing_targets(rf):
    return [Target(f"bearings[{i}]" + (f" {b.get('name')}" if b.get("name") else ""), {"index": i})
            for i, b in enumerate(rf.data.get("bearings", []))]


@register
class BearingStiffness(ModalCandidate):
    name = "bearing_stiffness"
    changes = "stiffness of one bearing (one factor on kxx, kxy, kyx, kyy)"

    def targets(self, rf, definition):
        return bearing_targets(rf)

    def parameters(self, rf, definition, target):
        return [Param("stiffness_factor", "-", (1.0, 0.5, 2.0), 0.05, 20.0, True, 1.0)]

    def apply(self, rf, target, values):
        i, f = target.data["index"], values["stiffness_factor"]
        out = rf.copy()
        t = out.data["bearings"][i]
        ch = []
        for k in K_KEYS:
            if k in t:
                before = t[k]
                t[k] = scale(before, f)
                ch.append(Change(f"bearings[{i}].{k}", fmt(before), fmt(t[k]), "force/length",
                                 f"bearing stiffness x {f:.4g}"))
        return out, ch
