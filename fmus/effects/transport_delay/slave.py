"""FMI adapter of a pure transport delay per channel (converters, sensor electronics, a fieldbus).

Parameters ``delay_1``, ``delay_2`` [s] (0: pass-through, the default); any value, not only whole steps.
"""

from fmus.effects._slave import SignalEffectSlave
from fmus.effects.signal import transport_delay


class TransportDelay(SignalEffectSlave):
    """out_j(t) = in_j(t - d_j), averaged over the step."""

    description = "transport delay per channel for splicing into a signal path"
    PARAMETERS = tuple((f"delay_{j}", "s", 0.0, f"delay of channel {j}") for j in (1, 2))

    def matrices(self, params, h):
        return transport_delay([params["delay_1"], params["delay_2"]], h)
