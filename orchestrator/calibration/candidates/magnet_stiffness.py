"""The magnets of a passive magnetic bearing are weaker or stronger than calculated (e.g. low remanence)."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates._scalar import ScalarParameterCandidate


@register
class MagnetStiffness(ScalarParameterCandidate):
    name = "magnet_stiffness"
    changes = "a factor on the PMB spring stiffnesses (parameter tagged magnet_stiffness)"
    tag = "magnet_stiffness"
    unit = "1"
    ratio_bounds = (0.3, 3.0)
    ratio_starts = (0.7, 1.0, 1.3)
