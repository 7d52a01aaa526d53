"""One actuator axis delivers another force per volt than modelled: its current gain (amplifier
transconductance times k_i) differs, e.g. one amplifier at 82 %. A gain on that axis's command path."""

from orchestrator.calibration.candidates import register
from orchestrator.calibration.candidates.sensor_channel_gain import _ChannelGain


@register
class AxisCurrentGain(_ChannelGain):
    name = "axis_current_gain"
    changes = ("the current gain of one actuator axis (a gain_matrix FMU spliced into the actuator command "
               "path, diagonal entry)")
    path = "actuator"
