"""Dynamics in the sensor path: a first-order lag (the sensor's bandwidth, an anti-alias filter), per
channel or common to both, as a first_order_lag FMU spliced into the sensor path."""

from orchestrator.calibration.candidates import Candidate, ParameterSpec, register
from orchestrator.calibration.candidates._splice import channel_targets, set_values


@register
class SensorLag(Candidate):
    name = "sensor_lag"
    changes = "a first-order lag in the sensor path (first_order_lag FMU spliced in; time constant per channel)"

    def targets(self, spec):
        return channel_targets(spec, "sensor", common=True)

    def parameters(self, spec, target, features):
        h = spec.step_size
        return [ParameterSpec("time_constant", "s", (0.2 * h, 1.0 * h, 4.0 * h), 0.01 * h, 50.0 * h, nominal=0.0)]

    def apply(self, spec, target, values):
        return set_values(spec, "sensor", "first_order_lag",
                          {f"time_constant_{j + 1}": values["time_constant"] for j in target.data["channels"]})
