"""Anisotropic stiffness of one bearing: separate factors on ``kxx`` and ``kyy`` (0.05..20 each)."""

from __future__ import annotations

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Param, register
from orchestrator.calibration.modal.candidates._util import fmt, scale
from orchestrator.calibration.modal.candidates.bearing_stiffness import bearing_targets


@register
class BearingAnisotropy(ModalCandidate):
    name = "bearing_anisotropy"
    changes = "stiffness of one bearing, x and y separately (factors on kxx and kyy)"

    def targets(self, rf, definition):
        return bearing_targets(rf)

    def parameters(self, rf, definition, target):
        return [Param("kxx_factor", "-", (1.0, 0.5), 0.05, 20.0, True, 1.0),
                Param("kyy_factor", "-", (1.0, 2.0), 0.05, 20.0, True, 1.0)]

    def apply(self, rf, target, values):
        i = target.data["index"]
        out = rf.copy()
        t = out.data["bearings"][i]
        ch = []
        for k, p in (("kxx", "kxx_factor"), ("kyy", "kyy_factor")):
            before = t[k]
            t[k] = scale(before, values[p])
            ch.append(Change(f"bearings[{i}].{k}", fmt(before), fmt(t[k]), "force/length",
                             f"{k} x {values[p]:.4g}"))
        return out, ch
