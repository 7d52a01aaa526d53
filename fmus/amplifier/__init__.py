"""Power amplifier (first-order current loop, current and voltage limits) and push-pull AMB actuator."""

from fmus.amplifier.actuator import (
    actuator_force,
    coil_inductance,
    linear_gains,
    push_pull_force,
    theoretical_gains,
)
from fmus.amplifier.amplifier_actuator import AmplifierActuator
from fmus.amplifier.current_loop import amplifier_ss, amplifier_tf, step_coil_currents
from fmus.amplifier.parameters import AmplifierParameters

__all__ = [
    "AmplifierParameters",
    "AmplifierActuator",
    "actuator_force",
    "push_pull_force",
    "theoretical_gains",
    "linear_gains",
    "coil_inductance",
    "amplifier_ss",
    "amplifier_tf",
    "step_coil_currents",
]
