"""Crosstalk or misalignment between two sensor channels: the off-diagonal terms of a 2x2 gain matrix
spliced into the sensor path (a sensor reading a fraction of the other axis's motion)."""

from orchestrator.calibration.candidates import Candidate, ParameterSpec, Target, register
from orchestrator.calibration.candidates._splice import PATH_WORDS, path_connections, set_values, spliceable

LIMIT = 0.5  # |coupling| searched


class _Crosstalk(Candidate):
    path = ""

    def targets(self, spec):
        if not spliceable(spec) or len(path_connections(spec, self.path)) != 2:
            return []
        return [Target(f"{PATH_WORDS[self.path]}, channels 1 and 2", {"path": self.path})]

    def parameters(self, spec, target, features):
        return [ParameterSpec("g_12", "1", (0.0, 0.05, -0.05), -LIMIT, LIMIT, log=False, nominal=0.0),
                ParameterSpec("g_21", "1", (0.0, 0.05), -LIMIT, LIMIT, log=False, nominal=0.0)]

    def apply(self, spec, target, values):
        return set_values(spec, self.path, "gain_matrix", {"g_12": values["g_12"], "g_21": values["g_21"]})


@register
class SensorCrosstalk(_Crosstalk):
    name = "sensor_crosstalk"
    changes = "2x2 coupling between the sensor channels (gain_matrix FMU in the sensor path, off-diagonal)"
    path = "sensor"
