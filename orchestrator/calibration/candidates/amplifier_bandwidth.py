"""The power amplifier's current-loop bandwidth differs from the model."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates._scalar import ScalarParameterCandidate


@register
class AmplifierBandwidth(ScalarParameterCandidate):
    name = "amplifier_bandwidth"
    changes = "the amplifier bandwidth (parameter tagged amplifier_bandwidth)"
    tag = "amplifier_bandwidth"
    unit = "Hz"
    ratio_bounds = (0.1, 10.0)
    ratio_starts = (0.3, 1.0, 3.0)
