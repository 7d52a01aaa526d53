"""A displacement sensor's gain differs from its calibration."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates._scalar import ScalarParameterCandidate


@register
class SensorGain(ScalarParameterCandidate):
    name = "sensor_gain"
    changes = "the sensor gain (parameter tagged sensor_gain)"
    tag = "sensor_gain"
    unit = "V/m"
    ratio_bounds = (0.2, 5.0)
    ratio_starts = (0.8, 1.0, 1.25)
