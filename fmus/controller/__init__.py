"""Sampled AMB controller: sensor gain, ADC/DAC, PID + filters, notch, lead-lag, modal, viscoelastic
(TE/FE) laws, generic state space; excitation injection."""

from fmus.controller.laws import (
    controller_channels,
    controller_discrete_ss,
    controller_ss,
    restoring_law,
    siso_continuous_tf,
)
from fmus.controller.parameters import HMBTR_PID_LAW, N_CHANNELS, ControllerParameters, parse_law
from fmus.controller.sampled import SampledController

__all__ = [
    "ControllerParameters",
    "HMBTR_PID_LAW",
    "N_CHANNELS",
    "parse_law",
    "controller_channels",
    "controller_discrete_ss",
    "controller_ss",
    "restoring_law",
    "siso_continuous_tf",
    "SampledController",
]
