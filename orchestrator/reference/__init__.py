"""Independent references for checking the co-simulation: the physically timed sampled-data loop."""

from orchestrator.reference.from_system import NoLinearModelError, reference_from_system
from orchestrator.reference.sampled_data import (
    ContinuousPlant,
    DigitalController,
    SampledDataLoop,
    command_response,
    continuous_inputs,
    continuous_poles,
    frequency_response,
    lift,
    poles,
    record_response,
    spectral_radius,
)

__all__ = [
    "ContinuousPlant",
    "DigitalController",
    "NoLinearModelError",
    "SampledDataLoop",
    "command_response",
    "continuous_inputs",
    "continuous_poles",
    "frequency_response",
    "lift",
    "poles",
    "record_response",
    "reference_from_system",
    "spectral_radius",
]
