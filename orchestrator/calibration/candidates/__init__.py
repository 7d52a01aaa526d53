"""The library of candidate effects: one plug-in module per effect, found automatically.

A candidate is a subclass of :class:`Candidate` decorated with :func:`register`. It declares

- ``name``: the effect type reported to the user (``"housing_mode"``, ``"actuator_stiffness"``, ...);
- ``changes``: which parameter or component it changes, in words (shown in the report);
- ``targets(spec)``: where in a loop it can apply (found by parameter *tags*, never by component names);
- ``parameters(spec, target, features)``: its free parameters with bounds and starting values;
- ``apply(spec, target, values)``: the edited :class:`~orchestrator.calibration.loop_model.LoopSpec`;
- optionally ``implausible(spec, target, values, data)``: why fitted values are not credible (or None).

Adding an effect is adding a module here; nothing else changes. Nothing in a candidate may know which
effect a dataset contains: starting values come from the residual's features and the nominal model.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Mapping
from dataclasses import dataclass, field

from orchestrator.calibration.characterize import ResidualFeatures
from orchestrator.calibration.loop_model import LoopSpec

_REGISTRY: dict[str, type[Candidate]] = {}
_loaded = False


@dataclass(frozen=True)
class ParameterSpec:
    """A free parameter of a candidate: fitted in log space when ``log`` (positive quantities)."""

    name: str
    unit: str
    initial: tuple[float, ...]
    lower: float
    upper: float
    log: bool = True
    nominal: float | None = None  # the model's value before the change, when the effect changes one


@dataclass(frozen=True)
class Target:
    """Where a candidate applies: a label for people plus what ``apply`` needs."""

    label: str
    data: Mapping = field(default_factory=dict)


class Candidate:
    """Base class of candidate effects (see the module docstring)."""

    name: str = ""
    changes: str = ""

    def targets(self, spec: LoopSpec) -> list[Target]:
        raise NotImplementedError

    def parameters(self, spec: LoopSpec, target: Target, features: ResidualFeatures) -> list[ParameterSpec]:
        raise NotImplementedError

    def apply(self, spec: LoopSpec, target: Target, values: Mapping[str, float]) -> LoopSpec:
        raise NotImplementedError

    def implausible(self, spec: LoopSpec, target: Target, values: Mapping[str, float], data) -> str | None:
        """Why these fitted values are not physically credible for this data (one line), or None.

        ``data`` is the :class:`~orchestrator.calibration.residual.FrfData` fitted (its band, coherence).
        """
        return None

    def physical(self, spec: LoopSpec, target: Target, values: Mapping[str, float]) -> dict[str, float]:
        """The fitted values as the user reads them (signed, in the model's own parameters)."""
        return dict(values)


def register(cls: type[Candidate]) -> type[Candidate]:
    """Class decorator adding a candidate to the library."""
    if not cls.name:
        raise TypeError(f"candidate {cls.__name__} has no name")
    _REGISTRY[cls.name] = cls
    return cls


def library() -> list[Candidate]:
    """One instance of every registered candidate (importing every module of this package first)."""
    global _loaded
    if not _loaded:
        for info in pkgutil.iter_modules(__path__):
            importlib.import_module(f"{__name__}.{info.name}")
        _loaded = True
    return [cls() for _, cls in sorted(_REGISTRY.items())]
