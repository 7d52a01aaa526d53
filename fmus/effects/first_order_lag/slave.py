"""FMI adapter of a first-order lag per channel (a sensor's bandwidth, an anti-alias filter).

Parameters ``time_constant_1``, ``time_constant_2`` [s] (0: pass-through, the default).
"""

from fmus.effects._slave import SignalEffectSlave
from fmus.effects.signal import first_order_lag


class FirstOrderLag(SignalEffectSlave):
    """out_j = in_j / (1 + s tau_j), input held over the step."""

    description = "first-order lag per channel for splicing into a signal path"
    PARAMETERS = tuple((f"time_constant_{j}", "s", 0.0, f"time constant of channel {j}") for j in (1, 2))

    def matrices(self, params, h):
        return first_order_lag([params["time_constant_1"], params["time_constant_2"]], h)
