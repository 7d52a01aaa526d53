"""FMI adapter of the 2x2 gain matrix ``out = G in`` (per-channel gains, crosstalk, misalignment).

Parameters ``g_11, g_12, g_21, g_22`` [1] (row = output, column = input; default the identity).
"""

from fmus.effects._slave import SignalEffectSlave
from fmus.effects.signal import gain_matrix


class GainMatrix(SignalEffectSlave):
    """out_i = sum_j g_ij in_j."""

    description = "2x2 gain matrix (per-channel gains and crosstalk) for splicing into a signal path"
    PARAMETERS = tuple((f"g_{i}{j}", "1", 1.0 if i == j else 0.0, f"gain from in_{j} to out_{i}")
                       for i in (1, 2) for j in (1, 2))
    DEPENDS = {0: (0, 1), 1: (0, 1)}

    def matrices(self, params, h):
        return gain_matrix([[params["g_11"], params["g_12"]], [params["g_21"], params["g_22"]]])
