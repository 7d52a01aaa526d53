"""One sensor channel's gain differs from its calibration (a gain matrix spliced into the sensor path)."""

from orchestrator.calibration.candidates import Candidate, ParameterSpec, register
from orchestrator.calibration.candidates._splice import channel_targets, set_values


class _ChannelGain(Candidate):
    path = ""

    def targets(self, spec):
        return channel_targets(spec, self.path)

    def parameters(self, spec, target, features):
        return [ParameterSpec("gain", "1", (0.9, 1.1), 0.2, 5.0, nominal=1.0)]

    def apply(self, spec, target, values):
        j = target.data["channels"][0] + 1
        return set_values(spec, self.path, "gain_matrix", {f"g_{j}{j}": values["gain"]})


@register
class SensorChannelGain(_ChannelGain):
    name = "sensor_channel_gain"
    changes = ("the gain of one sensor channel (a gain_matrix FMU spliced into the sensor path, diagonal "
               "entry)")
    path = "sensor"
