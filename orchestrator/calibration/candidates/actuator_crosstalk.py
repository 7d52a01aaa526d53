"""Coupling between two actuator axes' commands (a misaligned actuator, crosstalk in the amplifier): the
off-diagonal terms of a 2x2 gain matrix spliced into the actuator command path."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates.sensor_crosstalk import _Crosstalk


@register
class ActuatorCrosstalk(_Crosstalk):
    name = "actuator_crosstalk"
    changes = ("2x2 coupling between the actuator command channels (gain_matrix FMU in the actuator command "
               "path, off-diagonal)")
    path = "actuator"
