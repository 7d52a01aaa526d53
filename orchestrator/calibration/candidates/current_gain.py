"""The actuator's current gain k_i differs from the model."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates._scalar import ScalarParameterCandidate


@register
class CurrentGain(ScalarParameterCandidate):
    name = "current_gain"
    changes = "the actuator current gain k_i (parameter tagged actuator_current_gain)"
    tag = "actuator_current_gain"
    unit = "N/A"
    ratio_bounds = (0.2, 5.0)
