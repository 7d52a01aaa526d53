"""Shared machinery of candidates that change one tagged scalar parameter.

Targets are each tagged component on its own, plus (when several components carry the tag) all of them
scaled by one common factor: one parameter instead of several when the same design error affects every
bearing, as an actuator constant usually does. The information criterion decides between them.
"""

from __future__ import annotations

from collections.abc import Mapping

from orchestrator.calibration.candidates import Candidate, ParameterSpec, Target
from orchestrator.calibration.loop_model import LoopSpec

ALL = "all"


class ScalarParameterCandidate(Candidate):
    """Base for a candidate that re-estimates the parameter behind ``tag``."""

    tag: str = ""
    unit: str = ""
    ratio_bounds: tuple[float, float] = (0.05, 20.0)
    ratio_starts: tuple[float, ...] = (0.5, 1.0, 2.0)

    def targets(self, spec: LoopSpec) -> list[Target]:
        found = spec.tagged(self.tag)
        targets = [Target(f"{c.name}.{param}", {"items": ((c.name, param),)}) for c, _, param in found]
        if len(found) > 1:
            items = tuple((c.name, param) for c, _, param in found)
            targets.append(Target(f"{ALL} {self.tag} (common factor)", {"items": items, "common": True}))
        return targets

    def _nominal(self, spec: LoopSpec, target: Target) -> list[float]:
        return [float(spec.component(c).parameters[p]) for c, p in target.data["items"]]

    def parameters(self, spec, target, features) -> list[ParameterSpec]:
        nominal = self._nominal(spec, target)
        lo, hi = self.ratio_bounds
        if target.data.get("common"):
            return [ParameterSpec("factor", "1", self.ratio_starts, lo, hi, nominal=1.0)]
        v = nominal[0]
        # Fit the magnitude in log space; the sign of the nominal value is kept (see physical()).
        return [ParameterSpec(target.data["items"][0][1], self.unit,
                              tuple(abs(v) * r for r in self.ratio_starts), abs(v) * lo, abs(v) * hi,
                              nominal=v)]

    def apply(self, spec: LoopSpec, target: Target, values: Mapping[str, float]) -> LoopSpec:
        nominal = self._nominal(spec, target)
        for (comp, param), v in zip(target.data["items"], nominal, strict=True):
            if target.data.get("common"):
                new = v * values["factor"]
            else:
                new = values[param] * (-1.0 if v < 0 else 1.0)
            spec = spec.with_parameter(comp, param, new)
        return spec

    def physical(self, spec, target, values):
        """Signed new values of every parameter the target changes (plus the common factor, if any)."""
        out = {}
        for (comp, param), v in zip(target.data["items"], self._nominal(spec, target), strict=True):
            if target.data.get("common"):
                out[f"{comp}.{param}"] = v * values["factor"]
            else:
                out[param] = values[param] * (-1.0 if v < 0 else 1.0)
        if target.data.get("common"):
            out["factor"] = values["factor"]
        return out
