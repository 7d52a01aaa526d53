"""A bearing's or actuator's displacement stiffness differs from the model (k_x, magnet stiffness)."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates._scalar import ScalarParameterCandidate


@register
class ActuatorStiffness(ScalarParameterCandidate):
    name = "actuator_stiffness"
    changes = "the actuator's negative displacement stiffness k_x (parameter tagged actuator_negative_stiffness)"
    tag = "actuator_negative_stiffness"
    unit = "N/m"
