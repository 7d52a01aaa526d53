"""A pure transport delay in the sensor path (sensor electronics, converters, a fieldbus), per channel or
common, as a transport_delay FMU spliced into the sensor path; separate from the controller's computation
delay (``time_delay``), which delays only the command, not the measured signal."""

from orchestrator.calibration.candidates import Candidate, ParameterSpec, register
from orchestrator.calibration.candidates._splice import channel_targets, set_values


@register
class SensorDelay(Candidate):
    name = "sensor_delay"
    changes = "a transport delay in the sensor path (transport_delay FMU spliced in; delay per channel)"

    def targets(self, spec):
        return channel_targets(spec, "sensor", common=True)

    def parameters(self, spec, target, features):
        h = spec.step_size
        guess = max(float(max(features.delay_s.max(), 0.0)), 0.1 * h)
        return [ParameterSpec("delay", "s", (guess, 0.5 * h, 2.0 * h), 0.0, 20.0 * h, log=False, nominal=0.0)]

    def apply(self, spec, target, values):
        return set_values(spec, "sensor", "transport_delay",
                          {f"delay_{j + 1}": max(values["delay"], 0.0) for j in target.data["channels"]})
