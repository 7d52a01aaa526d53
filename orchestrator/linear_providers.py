"""Linear models of the project's FMUs, and the analytic loop of an SSP system built from them.

A *provider* turns an FMU's parameter values (as the SSP system resolves them, defaults from the FMU's
modelDescription otherwise) into a :class:`~orchestrator.linear_system.DiscreteComponent` in the
read-after-step form the Jacobi master sees, using the same physics objects the FMU steps
(``fmus.amplifier``, ``fmus.controller``, ``fmus.rotor``, ``fmus.support`` through
:mod:`orchestrator.support_provider`): the analytic model and the co-simulation differ only in numerics.
Providers are keyed by the FMU's ``modelName``; an FMU without a provider (a third-party FMU) gets a model
identified by co-simulating it alone (:mod:`orchestrator.identified_provider`), or a one-line error naming
it when it cannot be identified.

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
    # F_mean: the force averaged over the step with u and x held. The current i(s) = i* + (i_n - i*) e^{-wa s}
    # (i* = k_a u) has the mean m_{n+1} = c1 i_n + (1 - c1) i*, c1 = (1 - ad) / (wa h), carried as a second
    # state per axis: well conditioned for any wa h (an ideal current source, wa h >> 1, gives m = i*).
    c1 = -np.expm1(-wa * h) / (wa * h)
    n = len(axes)
    A = np.block([[np.eye(n) * ad, np.zeros((n, n))], [np.eye(n) * c1, np.zeros((n, n))]])
    B = np.zeros((2 * n, len(ins)))
    C, D = np.zeros((len(outs), 2 * n)), np.zeros((len(outs), len(ins)))
    for k, ax in enumerate(axes):
        B[k, ins.index(f"{ax}.u")] = (1 - ad) * p.amplifier_gain
        B[n + k, ins.index(f"{ax}.u")] = (1 - c1) * p.amplifier_gain
        for name, state, c, d in ((f"{ax}.F", k, k_i, -k_x), (f"{ax}.F_mean", n + k, k_i, -k_x),
                                  (f"{ax}.i_c", k, 1.0, 0.0), (f"{ax}.i_1", k, 1.0, 0.0),
                                  (f"{ax}.i_2", k, -1.0, 0.0)):
            if name in outs:
                C[outs.index(name), state] = c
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
    """The sampled controller at communication step ``h = Ts / N`` (timing: fmus/controller/sampled.py).

    State ``[x, c_k, c_{k-1}, ..., c_{k-R+1}]``: the law's state and the last R DAC commands (all four
    channels). The step of phase 0 (``n = k N``) takes sample k from the inputs set before it:
    ``c_k = Cd x_k + Dd ks y + exc`` on the law's channels, ``exc`` on the others, ``x <- Ad x + Bd ks y``,
    the history shifts; the other phases hold. The output read after a phase-j step is the delayed DAC
    signal averaged over it, ``sum_r w_r(j) c_{k-r}`` with the overlap weights
    :func:`fmus.controller.sampled.hold_weights` of the same convention: no direct feedthrough on ``u``
    (``v = ks y`` keeps it). N = 1 gives a time-invariant model; N > 1 an N-periodic one (``phases``).
    """
    from fmus.controller import controller_discrete_ss
    from fmus.controller.laws import controller_channels
    from fmus.controller.sampled import hold_weights, total_delay
    from fmus.errors import DefinitionError

    p = _ctl_params(params)
    Ad, Bd, Cd, Dd, Ts = controller_discrete_ss(p)
    try:
        delay = total_delay(p)
    except DefinitionError as exc:
        raise WiringError(f"linear model: controller {exc}") from None
    N = int(round(Ts / h)) if h > 0 else 0
    if N < 1 or abs(N * h - Ts) > 1e-9 * Ts:
        raise WiringError(
            f"linear model: the communication step {h:g} s does not divide the controller period "
            f"sample_period = {Ts:g} s; use a step Ts/N (N = 1, 2, 3, ...: e.g. {Ts / 4:g} s)")
    ins, outs, _ = _fmu_inputs_outputs(fmu)
    used = [c - 1 for c in controller_channels(p)]
    ks = p.sensor_gain
    nch = 4
    y_cols = [ins.index(f"ch_{c + 1}.y") for c in used]
    e_cols = [ins.index(f"ch_{k + 1}.exc") for k in range(nch)]
    nx = Ad.shape[0]
    # History depth: a step overlaps the holds of samples back to (delay + Ts) / Ts.
    K = int(np.ceil(delay / Ts - 1e-9)) + 2
    R = K + 1
    Ns = nx + R * nch

    def slot(r):
        return slice(nx + r * nch, nx + (r + 1) * nch)

    # Phase 0: take the sample.
    A0, B0 = np.zeros((Ns, Ns)), np.zeros((Ns, len(ins)))
    A0[:nx, :nx] = Ad
    B0[:nx, y_cols] = Bd * ks
    for i, c in enumerate(used):
        A0[nx + c, :nx] = Cd[i]
        B0[nx + c, y_cols] = Dd[i] * ks
    for k in range(nch):
        B0[nx + k, e_cols[k]] = 1.0
    for r in range(1, R):
        A0[slot(r), slot(r - 1)] = np.eye(nch)
    Ahold, Bhold = np.eye(Ns), np.zeros((Ns, len(ins)))

    D = np.zeros((len(outs), len(ins)))
    for k in range(nch):
        if f"ch_{k + 1}.v" in outs:
            D[outs.index(f"ch_{k + 1}.v"), ins.index(f"ch_{k + 1}.y")] = ks
    phases = []
    for j in range(N):
        C = np.zeros((len(outs), Ns))
        # After the phase-j step of period k the newest command is c_k: offset the clock by K periods so
        # that every index is >= 0 (the weights depend on the phase only).
        for m, wt in hold_weights(delay, Ts, (K + j / N) * Ts, (K + (j + 1) / N) * Ts):
            r = K - m
            if not 0 <= r < R:
                raise AssertionError(f"controller history slot {r} out of range")  # R covers the delay
            for k in range(nch):
                if f"ch_{k + 1}.u" in outs:
                    C[outs.index(f"ch_{k + 1}.u"), nx + r * nch + k] += wt
        A, B = (A0, B0) if j == 0 else (Ahold, Bhold)
        phases.append((A, B, C, D))
    A, B, C, D = phases[0]
    return DiscreteComponent("controller", A, B, C, D, ins, outs, tuple(phases) if N > 1 else ())


def _ctl_tags(params, fmu):
    return {"sensor_gain": "sensor_gain", "extra_delay": "extra_delay"}


def _no_metadata(params, fmu):
    return {}


PROVIDERS.update({
    "rotor": Provider(_rotor_build, _rotor_tags, _rotor_metadata, _identity_resolve),
    "amplifier": Provider(_amp_build, _amp_tags, _no_metadata, _amp_resolve),
    "controller": Provider(_ctl_build, _ctl_tags, _no_metadata, _identity_resolve),
})


def _register_support():
    from orchestrator import support_provider as sp

    PROVIDERS[sp.KIND] = Provider(sp.build, sp.tags, sp.metadata, sp.resolve)


_register_support()  # the viscoelastic ring support (exact Hermite step map, orchestrator/support_provider.py)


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
                              "needs every component at the macro step (remove its rc:Step multiple)")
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
        from orchestrator.bundle import resolve

        # On a Dask worker elsewhere the FMU is in the unpacked bundle of its folder.
        return self.fn(params, h, Path(resolve(self.fmu)))

    def __eq__(self, other):
        return isinstance(other, _bind) and (self.fn, self.fmu) == (other.fn, other.fmu)

    def __hash__(self):
        return hash((self.fn, self.fmu))


import orchestrator.calibration.effect_providers  # noqa: E402,F401 - registers the effect FMUs (H8)
