"""Rotor physics: FE Timoshenko rotor, imported modal models, modes, Campbell diagram, FRF, reduction.

Public entry points (SI units; speeds in rad/s unless the name says rpm):

- :func:`load_rotor` (TOML -> :class:`RotorDefinition` or :class:`ModalStateSpace`)
- :func:`load_linear_model` (TOML -> :class:`LinearRotorModel`, the FMU's contract)
- :func:`modes`, :func:`campbell`, :func:`receptance`, :func:`unbalance_response`
"""

from __future__ import annotations

from pathlib import Path

from fmus.errors import DefinitionError
from fmus.rotor import campbell as _campbell_mod
from fmus.rotor import modal as _modal_mod
from fmus.rotor.assembly import RotorModel, ShaftElements, assemble
from fmus.rotor.campbell import CampbellResult
from fmus.rotor.definition import ReductionSpec, RotorDefinition, load_rotor
from fmus.rotor.frf import Receptance, receptance
from fmus.rotor.linear import LinearRotorModel, zoh_discretize
from fmus.rotor.modal import ModalResult
from fmus.rotor.modal_import import ModalStateSpace, to_linear_model
from fmus.rotor.reduction import guyan_reduction, modal_reduction
from fmus.rotor.unbalance import UnbalanceResponse, unbalance_response

__all__ = [
    "CampbellResult",
    "LinearRotorModel",
    "ModalResult",
    "ModalStateSpace",
    "Receptance",
    "ReductionSpec",
    "RotorDefinition",
    "RotorModel",
    "ShaftElements",
    "UnbalanceResponse",
    "as_model",
    "assemble",
    "campbell",
    "guyan_reduction",
    "load_linear_model",
    "load_rotor",
    "modal_reduction",
    "modes",
    "receptance",
    "to_linear_model",
    "unbalance_response",
    "zoh_discretize",
]


def as_model(obj) -> RotorModel | LinearRotorModel:
    """An analysable model from a path, a definition or a model (FE definitions are assembled)."""
    if isinstance(obj, (str, Path)):
        obj = load_rotor(obj)
    if isinstance(obj, RotorDefinition):
        try:
            return obj.model()
        except ValueError as exc:
            raise DefinitionError(obj.file, None, str(exc)) from None
    if isinstance(obj, ModalStateSpace):
        return to_linear_model(obj)
    if isinstance(obj, (RotorModel, LinearRotorModel)):
        return obj
    raise TypeError(f"not a rotor model: {type(obj).__name__}")


def load_linear_model(path, *, n_modes: int | None = None) -> LinearRotorModel:
    """The :class:`LinearRotorModel` of a rotor file.

    For ``kind = "modal"`` the file's model (first ``n_modes`` modes if given); for ``kind = "fe"`` the
    reduction its ``[reduction]`` table declares (``n_modes`` overrides the table's number of modes).
    """
    d = load_rotor(path)
    if isinstance(d, ModalStateSpace):
        return to_linear_model(d, n_modes=n_modes)
    r = d.reduction
    if r is None:
        raise DefinitionError(
            d.file,
            "reduction",
            "missing required field: an FE rotor needs a [reduction] "
            "table (inputs, outputs) to become a linear model",
        )
    model = as_model(d)
    speed = r.speed_rpm * 2 * 3.141592653589793 / 60
    try:
        if r.method == "guyan":
            lin = guyan_reduction(model, r.inputs, r.outputs, speed=speed, planar=r.planar)
        else:
            lin = modal_reduction(
                model, r.inputs, r.outputs, n_modes=n_modes or r.n_modes, speed=speed, planar=r.planar
            )
    except ValueError as exc:
        raise DefinitionError(d.file, "reduction", str(exc)) from None
    meta = dict(d.metadata)
    meta.update(lin.metadata)
    from dataclasses import replace

    return replace(lin, metadata=meta, description=f"{Path(d.file).name}: {lin.description}")


def modes(model, speed: float = 0.0, *, keep_shapes=False, n_modes: int | None = None) -> ModalResult:
    """Modes of a rotor (path, definition or model) at spin speed ``speed`` [rad/s].

    See :func:`fmus.rotor.modal.modes` (``n_modes`` selects the fast Ritz-basis solution).
    """
    return _modal_mod.modes(as_model(model), speed, keep_shapes=keep_shapes, n_modes=n_modes)


def campbell(
    model, speeds, *, n_modes: int = 12, n_basis: int | None = 60, max_damping_ratio: float = 0.5,
    tol: float = 1e-5,
) -> CampbellResult:
    """Campbell diagram over ``speeds`` [rad/s]; see :func:`fmus.rotor.campbell.campbell`."""
    return _campbell_mod.campbell(
        as_model(model), speeds, n_modes=n_modes, n_basis=n_basis, max_damping_ratio=max_damping_ratio, tol=tol
    )
