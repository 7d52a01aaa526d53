"""A support element's stiffness differs from the model (e.g. a PMB's magnet stiffness, a damper ring)."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates._scalar import ScalarParameterCandidate


@register
class SupportStiffness(ScalarParameterCandidate):
    name = "support_stiffness"
    changes = "the stiffness of a support element (parameter tagged support_stiffness)"
    tag = "support_stiffness"
    unit = "N/m"
    ratio_bounds = (0.2, 5.0)
    ratio_starts = (0.7, 1.0, 1.4)
