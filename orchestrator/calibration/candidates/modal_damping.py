"""The rotor's modal damping differs from the model (one common factor on the flexible modes)."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates._scalar import ScalarParameterCandidate


@register
class ModalDamping(ScalarParameterCandidate):
    name = "modal_damping"
    changes = "the rotor's modal damping scale (parameter tagged modal_damping_scale)"
    tag = "modal_damping_scale"
    unit = "1"
    ratio_bounds = (0.05, 20.0)
    ratio_starts = (0.3, 1.0, 3.0)
