"""Linear models of the project's FMUs, and the analytic loop of an SSP system built from them.

A *provider* turns an FMU's parameter values (as the SSP system resolves them, defaults from the FMU's
modelDescription otherwise) into a :class:`~orchestrator.linear_system.DiscreteComponent` in the
read-after-step form the Jacobi master sees, using the same physics objects the FMU steps
(``fmus.amplifier``, ``fmus.controller``, ``fmus.rotor``): the analytic model and the co-simulation
differ only in numerics. Providers are keyed by the FMU's ``modelName``; an FMU without a provider (a
third-party FMU) gets a model identified by co-simulating it alone (:mod:`orchestrator.identified_provider`),
or a one-line error naming it when it cannot be identified.

Each provider also declares *tags* (what its parameters mean physically, for calibration candidates) and
*metadata* (sizes that give candidates sensible bounds).
"""

from __future__ import annotations

import functools
import io
import warnings
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from types import MappingProxyType

import numpy as np
from fmpy import read_model_description

from fmus.rotor.linear import zoh_discretize
from orchestrator.calibration.loop_model import ComponentModel, LoopSpec
from orchestrator.errors import WiringError
from orchestrator.linear_system import DiscreteComponent, LinearConnection


@dataclass(frozen=True)
class Provider:
    build: callable
    tags: callable      # (parameters, fmu_path) -> dict tag -> parameter name
    metadata: callable  # (parameters, fmu_path) -> dict
    resolve: callable   # (parameters, fmu_path) -> parameters with defaults made explicit


PROVIDERS: dict[str, Provider] = {}


@functools.lru_cache(maxsize=64)
def _fmu_inputs_outputs(fmu: Path) -> tuple[tuple[str, ...], tuple[str, ...], dict]:
    # validate=False: a third-party FMU with a sloppy description must still get a clear "no linear model".
    md = read_model_description(str(fmu), validate=False)
    ins = tuple(v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real")
    outs = tuple(v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    starts = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    return ins, outs, starts


# ------------------------------------------------------------------------------------------------ rotor
@functools.lru_cache(maxsize=16)
def _rotor_nominal(fmu: Path):
    from fmus.rotor.slave import MODEL_FILE, load_model_npz

    with zipfile.ZipFile(fmu) as z:
        data = z.read(f"resources/{MODEL_FILE}")
    return load_model_npz(io.BytesIO(data))


def _rotor_build(params: Mapping, h: float, fmu: Path) -> DiscreteComponent:
    from fmus.rotor.modifications import apply_modifications, modification_parameters

    nominal = _rotor_nominal(fmu)
    mods = {k: float(params[k]) for k in modification_parameters(nominal) if k in params}
    model = apply_modifications(nominal, mods)
    Ad, Bd = zoh_discretize(model.A(float(params.get("speed", 0.0))), model.B, h)
    ins, _, _ = _fmu_inputs_outputs(fmu)
    # Inputs the linear model does not use (speed, base motion, support reactions) get zero columns.
    B = np.zeros((Ad.shape[0], len(ins)))
    D = np.zeros((len(model.outputs), len(ins)))
    for j, name in enumerate(ins):
        base = name[:-4] if name.endswith("_ext") else name  # an external force acts like the bearing's
        if base in model.inputs:
            B[:, j] = Bd[:, model.inputs.index(base)]
            D[:, j] = model.D[:, model.inputs.index(base)]
    return DiscreteComponent("rotor", Ad, B, np.asarray(model.C), D, ins, tuple(model.outputs))


def _rotor_tags(params, fmu):
    from fmus.rotor.modifications import force_stations, is_modal_form, mass_stations

    nominal = _rotor_nominal(fmu)
    tags = {f"pedestal@{s}": f"pedestal.{s}" for s in force_stations(nominal)}
    tags.update({f"added_mass@{s}": f"added_mass.{s}" for s in mass_stations(nominal)})
    if is_modal_form(nominal):
        tags["modal_damping_scale"] = "modal_damping_scale"
    return tags


def _rotor_metadata(params, fmu):
    from fmus.rotor.modifications import mass_stations

    m = _rotor_nominal(fmu)
    # Effective mass seen at the first force station: 1 / (c_v b), the instantaneous mobility.
    mass = 10.0
    st = mass_stations(m)
    if st:
        b = m.B[:, m.inputs.index(f"{st[0]}.Fx")]
        c = m.C[m.outputs.index(f"{st[0]}.vx")]
        mass = float(1.0 / abs(c @ b))
    return {"rotor_mass": mass, "pedestal_min_hz": 2.0, "pedestal_max_hz": 2000.0}


def _identity_resolve(params, fmu):
    return dict(params)


# -------------------------------------------------------------------------------------------- amplifier
def _amp_params(params):
    from fmus.amplifier import AmplifierParameters

    names = {f.name for f in fields(AmplifierParameters)}
    return AmplifierParameters.from_fmu_parameters({k: v for k, v in params.items() if k in names})


def _amp_resolve(params, fmu):
    from fmus.amplifier import linear_gains

    p = dict(params)
    k_i, k_x = linear_gains(_amp_params(p))
    p["current_gain"], p["position_stiffness"] = k_i, k_x
    return p


def _amp_build(params: Mapping, h: float, fmu: Path) -> DiscreteComponent:
    from fmus.amplifier import linear_gains

    p = _amp_params(params)
    k_i, k_x = linear_gains(p)
    ins, outs, _ = _fmu_inputs_outputs(fmu)
    axes = sorted({n.split(".")[0] for n in ins})
    wa = 2 * np.pi * p.bandwidth_hz
    ad = np.exp(-wa * h)
    n = len(axes)
    A, B = np.eye(n) * ad, np.zeros((n, len(ins)))
    C, D = np.zeros((len(outs), n)), np.zeros((len(outs), len(ins)))
    for k, ax in enumerate(axes):
        B[k, ins.index(f"{ax}.u")] = (1 - ad) * p.amplifier_gain
        for name, c, d in ((f"{ax}.F", k_i, -k_x), (f"{ax}.i_c", 1.0, 0.0), (f"{ax}.i_1", 1.0, 0.0),
                           (f"{ax}.i_2", -1.0, 0.0)):
            if name in outs:
                C[outs.index(name), k] = c
                D[outs.index(name), ins.index(f"{ax}.x")] = d
    return DiscreteComponent("amplifier", A, B, C, D, ins, outs)


def _amp_tags(params, fmu):
    return {"actuator_negative_stiffness": "position_stiffness", "actuator_current_gain": "current_gain",
            "amplifier_bandwidth": "bandwidth_hz"}


# ------------------------------------------------------------------------------------------- controller
def _ctl_params(params):
    from fmus.controller import ControllerParameters

    names = {f.name for f in fields(ControllerParameters)}
    return ControllerParameters.from_fmu_parameters({k: v for k, v in params.items() if k in names})


def _ctl_build(params: Mapping, h: float, fmu: Path) -> DiscreteComponent:
    """The sampled controller at communication step ``h == Ts`` (see fmus/controller/sampled.py timing).

    Read after the step from t_k: the due sample k+1 computed with the inputs held since t_k,
    ``seq[0] = Cd x_{k+1} + Dd ks y_k``; earlier samples ``w[k+1-j]`` come from a history held in the state;
    the output is ``(1 - a) seq[n] + a seq[n+1]`` for a total delay of ``n + a`` samples.
    """
    from fmus.controller import controller_discrete_ss
    from fmus.controller.laws import controller_channels

    p = _ctl_params(params)
    Ad, Bd, Cd, Dd, Ts = controller_discrete_ss(p)
    if abs(h - Ts) > 1e-9 * Ts:
        raise WiringError(f"linear model: controller period {Ts} s differs from the communication step {h} s; "
                          "the analytic model needs them equal")
    ins, outs, _ = _fmu_inputs_outputs(fmu)
    used = [c - 1 for c in controller_channels(p)]
    ks = p.sensor_gain
    y_cols = [ins.index(f"ch_{c + 1}.y") for c in used]
    nx, m = Ad.shape[0], len(used)
    delay = p.computation_delay + p.extra_delay / Ts
    n = int(np.floor(delay + 1e-9))
    a = max(delay - n, 0.0)
    nh = n + 1                       # history slots w[k], ..., w[k-n]
    N = nx + nh * m
    A, B = np.zeros((N, N)), np.zeros((N, len(ins)))
    A[:nx, :nx] = Ad
    B[:nx, y_cols] = Bd * ks
    A[nx:nx + m, :nx] = Cd           # slot 0 <- w[k] = Cd x_k + Dd ks y_k
    B[nx:nx + m, y_cols] = Dd * ks
    for j in range(1, nh):
        A[nx + j * m:nx + (j + 1) * m, nx + (j - 1) * m:nx + j * m] = np.eye(m)
    # seq[0] on (x_{k+1}, y_k); seq[j >= 1] = history slot j - 1.
    Cw, Dw = np.zeros((m, N)), np.zeros((m, len(ins)))
    for weight, idx in ((1.0 - a, n), (a, n + 1)):
        if weight == 0.0:
            continue
        if idx == 0:
            Cw[:, :nx] += weight * Cd
            Dw[:, y_cols] += weight * Dd * ks
        else:
            Cw[:, nx + (idx - 1) * m:nx + idx * m] += weight * np.eye(m)
    C, D = np.zeros((len(outs), N)), np.zeros((len(outs), len(ins)))
    for k in range(4):
        name_u, name_v = f"ch_{k + 1}.u", f"ch_{k + 1}.v"
        if name_u in outs:
            D[outs.index(name_u), ins.index(f"ch_{k + 1}.exc")] = 1.0
            if k in used:
                i = used.index(k)
                C[outs.index(name_u)] = Cw[i]
                D[outs.index(name_u)] += Dw[i]
        if name_v in outs:
            D[outs.index(name_v), ins.index(f"ch_{k + 1}.y")] = ks
    return DiscreteComponent("controller", A, B, C, D, ins, outs)


def _ctl_tags(params, fmu):
    return {"sensor_gain": "sensor_gain", "extra_delay": "extra_delay"}


def _no_metadata(params, fmu):
    return {}


PROVIDERS.update({
    "rotor": Provider(_rotor_build, _rotor_tags, _rotor_metadata, _identity_resolve),
    "amplifier": Provider(_amp_build, _amp_tags, _no_metadata, _amp_resolve),
    "controller": Provider(_ctl_build, _ctl_tags, _no_metadata, _identity_resolve),
})


def fmu_kind(fmu: Path) -> str:
    """The project FMU kind of ``fmu`` (its modelName; a rotor FMU is named after its rotor but carries
    the rotor model file), or its modelName for any other FMU."""
    from fmus.rotor.slave import MODEL_FILE

    name = read_model_description(str(fmu), validate=False).modelName
    if name in PROVIDERS:
        return name
    with zipfile.ZipFile(fmu) as z:
        if f"resources/{MODEL_FILE}" in z.namelist():
            return "rotor"
    return name


# ------------------------------------------------------------------------------------- system -> loop
def _value(pv):
    return getattr(pv, "value", pv)


def loop_from_system(system, *, step_size: float, algorithm: str = "jacobi") -> LoopSpec:
    """The analytic loop of an SSP system at ``step_size`` with the master's ``algorithm`` delays.

    ``system`` is a :class:`orchestrator.master.System` (from ``load_system``); its Gauss-Seidel execution
    order is the master's own.

    A component whose FMU has no provider (a third-party FMU) is identified by co-simulating it alone
    (:func:`orchestrator.identified_provider.identify_fmu`, about its initial operating point, on the inputs and
    outputs the SSP connects); it gets no tags, so no candidate changes its parameters, and its metadata
    carry ``identified`` (order, fit error, nonlinearity), and an :class:`IdentifiedModelWarning` says so.

    Raises
    ------
    WiringError
        A connection has no linear meaning, or a component has no provider and cannot be identified
        (:class:`~orchestrator.identified_provider.IdentificationError`: nonlinear at the test amplitude,
        unstable, poor fit).
    """
    from orchestrator.master import execution_order

    structure = system.structure
    algorithm = algorithm.replace("-", "_")
    order = execution_order(system) if algorithm == "gauss_seidel" else ()
    comps = []
    for c in structure.components:
        if c.step_multiple != 1:
            raise WiringError(f"component {c.name!r}: step multiple {c.step_multiple}; the analytic model "
                              "needs every component at the macro step")
        kind = fmu_kind(c.source)
        prov = PROVIDERS.get(kind)
        if prov is None:
            comps.append(_identified_component(c, kind, structure, step_size))
            continue
        _, _, starts = _fmu_inputs_outputs(c.source)
        params = {k: v for k, v in starts.items() if v is not None}
        params.update({k: _value(v) for k, v in structure.parameters.get(c.name, {}).items()})
        params = prov.resolve(params, c.source)
        fmu = c.source
        comps.append(ComponentModel(
            c.name, kind, MappingProxyType(params),
            build=_bind(prov.build, fmu), tags=prov.tags(params, fmu), metadata=prov.metadata(params, fmu)))
    conns, sys_in, sys_out = [], {}, {}
    for k in structure.connections:
        if k.start_element and k.end_element:
            conns.append(LinearConnection((k.start_element, k.start_connector),
                                          (k.end_element, k.end_connector), k.factor, k.offset))
        elif k.end_element:
            sys_in.setdefault(k.start_connector, []).append(((k.end_element, k.end_connector), k.factor))
        elif k.start_element:
            sys_out[k.end_connector] = ((k.start_element, k.start_connector), k.factor)
    return LoopSpec(tuple(comps), tuple(conns), {k: tuple(v) for k, v in sys_in.items()}, sys_out, step_size,
                    algorithm=algorithm, order=tuple(order))


def _identified_component(c, kind: str, structure, step_size: float) -> ComponentModel:
    """The loop component of an FMU without a provider: its model identified by co-simulation."""
    from orchestrator.identified_provider import IdentifiedBuilder, IdentifiedModelWarning, identify_fmu

    # The variables the SSP connects, in the FMU's declaration order: unconnected inputs keep their start
    # values in the co-simulation, so they are the operating point, not inputs of the linear model.
    ins_used = {k.end_connector for k in structure.connections if k.end_element == c.name}
    outs_used = {k.start_connector for k in structure.connections if k.start_element == c.name}
    md = read_model_description(str(c.source), validate=False)
    order = [v.name for v in md.modelVariables]
    ins = tuple(n for n in order if n in ins_used)
    outs = tuple(n for n in order if n in outs_used)
    pvs = dict(structure.parameters.get(c.name, {}))
    ident = identify_fmu(c.source, pvs, step_size, inputs=ins, outputs=outs, name=c.name)
    warnings.warn(f"component {c.name!r}: FMU model {kind!r} has no linear provider; {ident.describe()}",
                  IdentifiedModelWarning, stacklevel=3)
    values = tuple(sorted((k, _value(v)) for k, v in pvs.items()))
    build = IdentifiedBuilder(Path(c.source), c.name, values, ins, outs, float(step_size), ident)
    return ComponentModel(c.name, kind, MappingProxyType(dict(values)), build=build, tags={},
                          metadata=MappingProxyType({"identified": ident.summary()}))


class _bind:
    """``build(params, h)`` with the FMU path bound; a class (not a lambda) so that Dask can pickle it."""

    def __init__(self, fn, fmu):
        self.fn, self.fmu = fn, Path(fmu)

    def __call__(self, params, h):
        return self.fn(params, h, self.fmu)

    def __eq__(self, other):
        return isinstance(other, _bind) and (self.fn, self.fmu) == (other.fn, other.fmu)

    def __hash__(self):
        return hash((self.fn, self.fmu))
