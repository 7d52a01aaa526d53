"""Linear provider of the viscoelastic ring support FMU (``fmus/support/slave.py``, modelName ``support``).

Registered in :data:`orchestrator.linear_providers.PROVIDERS`, so that a system holding ring supports
(examples/pmb_viscoelastic) gets their exact discrete model instead of one identified by co-simulation: the
FMU's step map at the communication step (:func:`fmus.support.linear.step_model`: exact Maxwell update for
the cubic Hermite input between the previous and the present inputs, instantaneous stiffness on the present
displacement) at the damper temperature the system sets (the ``temperature`` input's value in the SSP, its
start value otherwise; held constant, as in the linear regime). The material and ring come from the slave's
own parameter handling and validation (:meth:`ViscoelasticSupportSlave.support`), outside any FMU.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from fmus.errors import RotorcosimError
from orchestrator.errors import WiringError
from orchestrator.linear_system import DiscreteComponent

KIND = "support"
DISPLACEMENTS = ("x", "y", "tilt_x", "tilt_y")
VELOCITIES = ("vx", "vy", "tilt_rate_x", "tilt_rate_y")
OUTPUTS = ("Fx", "Fy", "Mx", "My")


@functools.lru_cache(maxsize=16)
def _interface(fmu: Path):
    md = read_model_description(str(fmu), validate=False)
    ins = tuple(v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real")
    outs = tuple(v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    starts = {v.name: v.start for v in md.modelVariables if v.causality == "input" and v.start is not None}
    return ins, outs, starts


def _slave(params: Mapping):
    """A :class:`ViscoelasticSupportSlave` (outside any FMU) with ``params`` set as the FMU would hold them."""
    from pythonfmu import Boolean, Integer

    from fmus.support.slave import ViscoelasticSupportSlave

    slave = ViscoelasticSupportSlave(instance_name="linear_model")
    kinds = {v.name: type(v) for v in slave.vars.values()}
    for k, v in params.items():
        kind = kinds.get(k)
        if kind is None:
            continue
        if kind is Boolean:
            value = str(v).strip().lower() in ("1", "true") if isinstance(v, str) else bool(v)
        elif kind is Integer:
            value = int(float(v))
        else:
            value = float(v)
        setattr(slave, k, value)
    return slave


def build(params: Mapping, h: float, fmu: Path) -> DiscreteComponent:
    """The support FMU's step at communication step ``h`` [s] as a read-after-step
    :class:`DiscreteComponent` on the FMU's own inputs and outputs (``temperature`` gets a zero column)."""
    from fmus.support.element import ViscoelasticElement
    from fmus.support.linear import step_model

    ins, outs, starts = _interface(Path(fmu))
    slave = _slave(params)
    temperature = float(params.get("temperature", starts.get("temperature", slave.temperature)))
    try:
        element = ViscoelasticElement(slave.support(), temperature=temperature)
    except RotorcosimError as exc:
        raise WiringError(f"linear model: support {exc}") from None
    try:
        A, Bw, C, Dw = step_model(element, h)
    except ValueError as exc:
        raise WiringError(f"linear model: support: {exc}") from None
    missing = [n for n in DISPLACEMENTS + VELOCITIES if n not in ins] + [n for n in OUTPUTS if n not in outs]
    if missing:
        raise WiringError(f"linear model: FMU {Path(fmu).name} lacks the support variables {missing}")
    cols = [ins.index(n) for n in DISPLACEMENTS + VELOCITIES]
    B, D = np.zeros((A.shape[0], len(ins))), np.zeros((len(outs), len(ins)))
    B[:, cols] = Bw
    rows = [OUTPUTS.index(n) if n in OUTPUTS else None for n in outs]
    Cf = np.zeros((len(outs), A.shape[0]))
    for i, r in enumerate(rows):
        if r is not None:
            Cf[i] = C[r]
            D[i, cols] = Dw[r]
    return DiscreteComponent(KIND, A, B, Cf, D, ins, outs)


def tags(params, fmu) -> dict:
    # No calibration candidate changes a ring through the loop model (the PMB calibration has its own).
    return {}


def metadata(params, fmu) -> dict:
    return {}


def resolve(params, fmu) -> dict:
    """``params`` with the damper temperature made explicit (the input's start value when unset)."""
    p = dict(params)
    if "temperature" not in p:
        _, _, starts = _interface(Path(fmu))
        if "temperature" in starts:
            p["temperature"] = starts["temperature"]
    return p
