"""The library of FE-level candidate effects for modal updating: one plug-in module per effect.

A candidate is a subclass of :class:`ModalCandidate` decorated with :func:`register`. It declares

- ``name`` (the effect type reported) and ``changes`` (what it changes, in words);
- ``targets(rf, definition)``: where it can apply (sections, stations, disks, bearings, materials);
- ``parameters(rf, definition, target)``: its free parameters with plausibility bounds (none for a discrete
  candidate such as a moved disk, which counts as one parameter in the evidence test);
- ``apply(rf, target, values)``: the edited :class:`~orchestrator.calibration.modal.model.RotorFile` and the
  list of :class:`Change` records written, commented, into the augmented rotor file.

Nothing in a candidate may know which effect a dataset contains: targets come from the rotor file, starting
values from the nominal model.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass, field

_REGISTRY: dict[str, type] = {}
_loaded = False


@dataclass(frozen=True)
class Param:
    """A free parameter: fitted in log space when ``log``; ``lower``/``upper`` are the plausibility bounds."""

    name: str
    unit: str
    initial: tuple[float, ...]
    lower: float
    upper: float
    log: bool = True
    nominal: float | None = None


@dataclass(frozen=True)
class Target:
    label: str
    data: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Change:
    """One edit of the rotor file: dotted ``field``, value before and after (file units), why."""

    field: str
    before: object
    after: object
    unit: str
    note: str


class ModalCandidate:
    name: str = ""
    changes: str = ""
    discrete: bool = False

    def targets(self, rf, definition) -> list[Target]:
        raise NotImplementedError

    def parameters(self, rf, definition, target) -> list[Param]:
        return []

    def apply(self, rf, target, values) -> tuple:
        raise NotImplementedError


def register(cls):
    _REGISTRY[cls.name] = cls
    return cls


def library() -> list[ModalCandidate]:
    """One instance of every candidate module in this package (sorted by name)."""
    global _loaded
    if not _loaded:
        for info in pkgutil.iter_modules(__path__):
            if not info.name.startswith("_"):
                importlib.import_module(f"{__name__}.{info.name}")
        _loaded = True
    return [_REGISTRY[k]() for k in sorted(_REGISTRY)]
