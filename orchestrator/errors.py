"""Errors of the orchestrator, on top of :mod:`fmus.errors`.

Each names the file, component, connector or field at fault so that the CLI can print one useful line.
"""

from __future__ import annotations

from fmus.errors import DefinitionError, RotorcosimError

__all__ = [
    "RotorcosimError",
    "DefinitionError",
    "SspError",
    "WiringError",
    "FmuError",
    "FmuStepError",
    "DatasetError",
    "ExperimentError",
]


class SspError(RotorcosimError):
    """An SSP archive, SystemStructure.ssd or .ssv file is invalid or uses an unsupported feature."""


class WiringError(RotorcosimError):
    """A connection names a missing connector, mismatches type or unit, or forms an unorderable loop."""


class FmuError(RotorcosimError):
    """An FMU could not be loaded, instantiated or initialized."""


class FmuStepError(FmuError):
    """An FMU returned fmi2Error/fmi2Fatal, or produced NaN/Inf, during the simulation."""


class DatasetError(RotorcosimError):
    """A measured dataset is malformed (missing column, NaN, non-monotonic frequency, unknown connector)."""


class ExperimentError(RotorcosimError):
    """An experiment definition cannot be run on the system it is applied to."""


class FmuDiscard(FmuStepError):
    """An FMU returned fmi2Discard from doStep: the master stops at the last completed communication point."""
