"""The sampled-data reference of an SSP system, from its parameter values and the FMUs' physics objects.

Each component becomes a *continuous* linear model (rotor: ``A(speed)``, ``B``, ``C``, ``D`` of its model
file with the modifications of :mod:`fmus.rotor.modifications`; amplifier-actuator: one
:func:`fmus.amplifier.amplifier_ss` per axis with the linearized gains; viscoelastic ring support: its
generalized Maxwell state space at the initial temperature) or the *digital* controller
(:func:`fmus.controller.controller_discrete_ss`, sensor gain, excitation added at the sample, delay
``computation_delay * Ts + extra_delay``; converters taken as ideal: the reference is linear). Several
controllers with one sample period and delay (the rig's one DSP clock; e.g. one per bearing plane) are one
block-diagonal digital controller; different periods or delays are refused. The components are joined
in continuous time by the SSP connections with their factors (offsets shift the operating point only);
none of the co-simulation's coupling code (communication step, Jacobi / Gauss-Seidel order) is used.

The controller FMU's analog pass-through ``ch_k.v = k_s ch_k.y`` is a continuous output. A system input
that drives a controller input (``ch_k.exc``) is *digital*: the controller samples it at ``t_k``; one that
drives a continuous component is continuous, and is held over the master's macro step when the reference
is built for one (``input_hold``: a master defines a system input at its communication points only; see
:mod:`orchestrator.reference.sampled_data`). A component of any other kind has no model here and is refused
with :class:`NoLinearModelError`.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import fields
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from scipy.linalg import block_diag

from fmus.errors import RotorcosimError
from orchestrator.reference.sampled_data import ContinuousPlant, DigitalController, SampledDataLoop

SUPPORTED_KINDS = ("rotor", "amplifier", "controller", "support")


class NoLinearModelError(RotorcosimError):
    """A component of the system has no continuous linear model in the reference."""


class _Block:
    """A continuous component: ``x' = A x + B u``, ``y = C x + D u`` with named inputs and outputs."""

    def __init__(self, name, A, B, C, D, inputs, outputs):
        self.name = name
        self.A, self.B, self.C, self.D = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, C, D))
        n = len(A)
        self.A = self.A.reshape(n, n)
        self.B = self.B.reshape(n, len(inputs))
        self.C = self.C.reshape(len(outputs), n)
        self.D = self.D.reshape(len(outputs), len(inputs))
        self.inputs, self.outputs = tuple(inputs), tuple(outputs)


def _description(fmu: Path):
    md = read_model_description(str(fmu), validate=False)
    ins = tuple(v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real")
    outs = tuple(v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    starts = {v.name: v.start for v in md.modelVariables if v.causality == "parameter" and v.start is not None}
    return md.modelName, ins, outs, starts


def _input_starts(fmu: Path) -> dict:
    md = read_model_description(str(fmu), validate=False)
    return {v.name: v.start for v in md.modelVariables if v.causality == "input" and v.start is not None}


def _kind(fmu: Path, model_name: str) -> str:
    """Project FMU kind: its modelName, or ``rotor`` for an FMU carrying a rotor model file."""
    from fmus.rotor.slave import MODEL_FILE

    if model_name in SUPPORTED_KINDS:
        return model_name
    with zipfile.ZipFile(fmu) as z:
        if f"resources/{MODEL_FILE}" in z.namelist():
            return "rotor"
    return model_name


def _parameters(comp, structure, starts) -> dict:
    params = dict(starts)
    params.update({k: getattr(v, "value", v) for k, v in structure.parameters.get(comp.name, {}).items()})
    return params


def _rotor_block(name, fmu, params, ins, outs, speed) -> _Block:
    from fmus.rotor.modifications import apply_modifications, modification_parameters
    from fmus.rotor.slave import MODEL_FILE, load_model_npz

    with zipfile.ZipFile(fmu) as z:
        nominal = load_model_npz(io.BytesIO(z.read(f"resources/{MODEL_FILE}")))
    mods = {k: float(params[k]) for k in modification_parameters(nominal) if k in params}
    model = apply_modifications(nominal, mods)
    A = model.A(float(speed))
    B = np.zeros((A.shape[0], len(ins)))
    D = np.zeros((len(model.outputs), len(ins)))
    for j, var in enumerate(ins):
        # "<station>.Fx_ext" is a force applied at the bearing station, like "<station>.Fx". Speed and
        # base-motion inputs do not enter the model linearized at constant speed and fixed frame.
        base = var[:-4] if var.endswith("_ext") else var
        if base in model.inputs:
            B[:, j] = model.B[:, model.inputs.index(base)]
            D[:, j] = model.D[:, model.inputs.index(base)]
    C = np.zeros((len(outs), A.shape[0]))
    Dout = np.zeros((len(outs), len(ins)))
    for i, var in enumerate(outs):
        if var in model.outputs:
            C[i] = model.C[model.outputs.index(var)]
            Dout[i] = D[model.outputs.index(var)]
    return _Block(name, A, B, C, Dout, ins, outs)


def _amplifier_block(name, params, ins, outs) -> _Block:
    from fmus.amplifier import AmplifierParameters, amplifier_ss

    names = {f.name for f in fields(AmplifierParameters)}
    p = AmplifierParameters.from_fmu_parameters({k: v for k, v in params.items() if k in names})
    axis = amplifier_ss(p)  # state i_c; inputs [u, x]; outputs [F, i_c]
    a, b, c, d = (np.asarray(m, float) for m in (axis.A, axis.B, axis.C, axis.D))
    axes = sorted({v.split(".")[0] for v in ins})
    n = len(axes)
    A, B = np.zeros((n, n)), np.zeros((n, len(ins)))
    C, D = np.zeros((len(outs), n)), np.zeros((len(outs), len(ins)))
    for k, ax in enumerate(axes):
        cols = [ins.index(f"{ax}.u"), ins.index(f"{ax}.x")]
        A[k, k] = a[0, 0]
        B[k, cols] = b[0]
        # Coil currents about the bias: i_1 = i_b + i_c, i_2 = i_b - i_c (perturbations +-i_c). F_mean, the
        # FMU's force averaged over its step, is a co-simulation device: the continuous force is F itself.
        for var, row, sign in ((f"{ax}.F", 0, 1.0), (f"{ax}.F_mean", 0, 1.0), (f"{ax}.i_c", 1, 1.0),
                               (f"{ax}.i_1", 1, 1.0), (f"{ax}.i_2", 1, -1.0)):
            if var in outs:
                C[outs.index(var), k] = sign * c[row, 0]
                D[outs.index(var), cols] = sign * d[row]
    return _Block(name, A, B, C, D, ins, outs)


def _support_block(name, params, ins, outs, starts_inputs) -> _Block:
    """The viscoelastic ring support at its (initial) temperature: :func:`fmus.support.element.
    element_state_space`, relative displacements in, forces on the stator out (the velocity inputs do not
    enter the generalized Maxwell model)."""
    from pythonfmu import Boolean, Integer

    from fmus.support.element import element_state_space
    from fmus.support.slave import ViscoelasticSupportSlave

    # The slave's own parameter handling and validation, outside any FMU (same parameter objects).
    slave = ViscoelasticSupportSlave(instance_name=name)
    kinds = {v.name: type(v) for v in slave.vars.values()}
    for k, v in params.items():
        if k in kinds:
            kind = kinds[k]
            value = (str(v).strip().lower() in ("1", "true") if isinstance(v, str) else bool(v)) \
                if kind is Boolean else (int(float(v)) if kind is Integer else float(v))
            setattr(slave, k, value)
    temperature = float(params.get("temperature", starts_inputs.get("temperature", slave.temperature)))
    A, B, C, D = element_state_space(slave.support(), temperature)
    cols = [ins.index(v) for v in ("x", "y", "tilt_x", "tilt_y")]
    Bf, Df = np.zeros((A.shape[0], len(ins))), np.zeros((4, len(ins)))
    Bf[:, cols], Df[:, cols] = B, D
    rows = [("Fx", "Fy", "Mx", "My").index(v) for v in outs]
    return _Block(name, A, Bf, C[rows], Df[rows], ins, outs)


def _controller_parts(name, params, ins, outs):
    """The digital law on the controller's inputs, its analog outputs as a static block, and its delay."""
    from fmus.controller import ControllerParameters, controller_discrete_ss
    from fmus.controller.laws import controller_channels

    names = {f.name for f in fields(ControllerParameters)}
    p = ControllerParameters.from_fmu_parameters({k: v for k, v in params.items() if k in names})
    Ad, Bd, Cd, Dd, Ts = controller_discrete_ss(p)
    used = list(controller_channels(p))
    ks = p.sensor_gain
    channels = sorted({int(v.split(".")[0][3:]) for v in ins if v.startswith("ch_")})
    sampled = tuple(ins)  # r: every controller input, sampled at t_k
    commands = tuple(f"ch_{k}.u" for k in channels if f"ch_{k}.u" in outs)
    m, nr, na = Ad.shape[0], len(sampled), len(commands)
    Bd_r, Dd_r = np.zeros((m, nr)), np.zeros((na, nr))
    Cd_r = np.zeros((na, m))
    for i, ch in enumerate(used):
        col = sampled.index(f"ch_{ch}.y")
        Bd_r[:, col] += Bd[:, i] * ks
    for row, var in enumerate(commands):
        ch = int(var.split(".")[0][3:])
        # The excitation is added to the command at the sample (digital injection); a channel the law does
        # not drive carries the excitation only.
        Dd_r[row, sampled.index(f"ch_{ch}.exc")] = 1.0
        if ch in used:
            i = used.index(ch)
            Cd_r[row] = Cd[i]
            for j, chj in enumerate(used):
                Dd_r[row, sampled.index(f"ch_{chj}.y")] += Dd[i, j] * ks
    delay = p.computation_delay * Ts + p.extra_delay
    law = DigitalController(Ad, Bd_r, Cd_r, Dd_r, Ts, delay)
    v_outs = tuple(v for v in outs if v.endswith(".v"))
    D = np.zeros((len(v_outs), len(ins)))
    for i, var in enumerate(v_outs):
        D[i, ins.index(var[:-2] + ".y")] = ks
    analog = _Block(name, np.zeros((0, 0)), np.zeros((0, len(ins))), np.zeros((len(v_outs), 0)), D, ins, v_outs)
    return law, analog, sampled, commands, p


def reference_from_system(system, *, speed: float = 0.0, input_hold: float = 0.0) -> SampledDataLoop:
    """The sampled-data reference of a loaded SSP system (:func:`orchestrator.master.load_system`).

    Parameters
    ----------
    system : orchestrator.master.System
    speed : float, optional
        Spin speed [rad/s] at which the rotor is linearized (the co-simulation's analytic model uses the
        rotor's ``speed`` parameter the same way; default standstill).
    input_hold : float, optional
        Macro step ``h`` [s] over which the system inputs are held (``Ts / N`` with a controller); 0
        (default): continuous inputs. :meth:`SampledDataLoop.held` changes it afterwards.

    Returns
    -------
    SampledDataLoop
        ``plant.inputs`` are the system inputs, ``plant.outputs`` the system outputs;
        ``metadata["controllers"]`` ``{component: ControllerParameters}`` of the controllers (absent without
        one), ``metadata["controller"]`` their names joined by ``", "`` (one controller: its name) and, for
        one controller, ``metadata["controller_parameters"]``. Several controllers are one stacked
        :class:`DigitalController` (:func:`_one_clock`); their commands and sampled inputs are then named
        ``<component>.<variable>`` (one controller: ``<variable>``).

    Raises
    ------
    NoLinearModelError
        A component of another kind, or controllers with different sample periods or delays.
    """
    structure = system.structure
    blocks: list[_Block] = []
    ctrls = []
    for comp in structure.components:
        model_name, ins, outs, starts = _description(comp.source)
        kind = _kind(comp.source, model_name)
        params = _parameters(comp, structure, starts)
        if kind == "rotor":
            blocks.append(_rotor_block(comp.name, comp.source, params, ins, outs,
                                       float(params.get("speed", speed))))
        elif kind == "amplifier":
            blocks.append(_amplifier_block(comp.name, params, ins, outs))
        elif kind == "support":
            blocks.append(_support_block(comp.name, params, ins, outs, _input_starts(comp.source)))
        elif kind == "controller":
            law, analog, sampled, commands, cparams = _controller_parts(comp.name, params, ins, outs)
            ctrls.append((comp.name, law, sampled, commands, cparams))
            blocks.append(analog)
        else:
            raise NoLinearModelError(
                f"check-coupling needs a linear model of every component; {comp.name!r} has none: FMU model "
                f"{model_name!r} is not one of the kinds the sampled-data reference models "
                f"({', '.join(SUPPORTED_KINDS)}); check a variant of the system without it, with what it "
                "feeds the rest as system inputs (e.g. prescribed base motion instead of a ship model)")
    return _assemble(system, blocks, _one_clock(structure.file, ctrls)).held(input_hold)


def _one_clock(file, ctrls):
    """The controllers of a system as one digital controller on one clock, or None without a controller.

    The controller FMUs sample at ``t_k = t0 + k Ts`` from the system's start ``t0`` (no phase parameter), so
    controllers with one ``Ts`` sample together: the rig's one DSP clock. Stacked, they are one
    :class:`DigitalController` whose state, sampled inputs and commands are the controllers' concatenated
    (block-diagonal ``Ad``, ``Bd``, ``Cd``, ``Dd``: no controller reads another's inputs). The lifted model
    has one hold delay, so the controllers must also share ``computation_delay * Ts + extra_delay``.

    Returns ``(names, law, sampled, commands, slots, metadata)``: ``slots = (inputs, commands)``, two dicts
    ``{(component, variable): index}`` into ``sampled`` and ``commands``.
    """
    if not ctrls:
        return None
    first, law0 = ctrls[0][0], ctrls[0][1]
    for name, law, *_ in ctrls[1:]:
        if abs(law.Ts - law0.Ts) > 1e-12 * law0.Ts:
            raise NoLinearModelError(
                f"{file}: controllers {first!r} (sample_period {law0.Ts:g} s) and {name!r} (sample_period "
                f"{law.Ts:g} s) sample at different periods; the reference handles controllers on one clock "
                "(one sample_period)")
        if abs(law.delay - law0.delay) > 1e-12 * law0.Ts:
            raise NoLinearModelError(
                f"{file}: controllers {first!r} (delay {law0.delay:g} s) and {name!r} (delay {law.delay:g} s, "
                "computation_delay * Ts + extra_delay) have different delays; the reference handles one delay "
                "for all controllers")
    several = len(ctrls) > 1
    sampled, commands, in_slots, cmd_slots = [], [], {}, {}
    for name, _, ins, cmds, _ in ctrls:
        for group, slots, names in ((sampled, in_slots, ins), (commands, cmd_slots, cmds)):
            for var in names:
                slots[(name, var)] = len(group)
                group.append(f"{name}.{var}" if several else var)
    law = DigitalController(*(block_diag(*(getattr(c[1], k) for c in ctrls)) for k in ("Ad", "Bd", "Cd", "Dd")),
                            law0.Ts, law0.delay)
    names = tuple(c[0] for c in ctrls)
    meta = {"controller": ", ".join(names), "controllers": {c[0]: c[4] for c in ctrls}}
    if not several:
        meta["controller_parameters"] = ctrls[0][4]
    return names, law, tuple(sampled), tuple(commands), (in_slots, cmd_slots), meta


def _assemble(system, blocks: list[_Block], ctrl) -> SampledDataLoop:
    """Join the continuous blocks by the SSP links in continuous time (own algebra, module docstring);
    ``ctrl`` is :func:`_one_clock`'s result."""
    sys_in, sys_out = list(system.inputs), list(system.outputs)
    ctrl_names = ctrl[0] if ctrl else ()
    sampled = ctrl[2] if ctrl else ()
    commands = ctrl[3] if ctrl else ()
    in_slots, cmd_slots = ctrl[4] if ctrl else ({}, {})
    x_off, u_off, y_off = {}, {}, {}
    nx = nu = ny = 0
    for b in blocks:
        x_off[b.name], u_off[b.name], y_off[b.name] = nx, nu, ny
        nx, nu, ny = nx + b.A.shape[0], nu + len(b.inputs), ny + len(b.outputs)
    blk = {b.name: b for b in blocks}
    Abd, Bbd, Cbd, Dbd = np.zeros((nx, nx)), np.zeros((nx, nu)), np.zeros((ny, nx)), np.zeros((ny, nu))
    for b in blocks:
        xs = slice(x_off[b.name], x_off[b.name] + b.A.shape[0])
        us = slice(u_off[b.name], u_off[b.name] + len(b.inputs))
        ys = slice(y_off[b.name], y_off[b.name] + len(b.outputs))
        Abd[xs, xs], Bbd[xs, us], Cbd[ys, xs], Dbd[ys, us] = b.A, b.B, b.C, b.D
    na, nq, nr = len(commands), len(sys_in), len(sampled)
    # Every continuous input and every sampled input as factor * (block output | command | system input).
    P, Ea, Eq = np.zeros((nu, ny)), np.zeros((nu, na)), np.zeros((nu, nq))
    Sy, Sa, Sq = np.zeros((nr, ny)), np.zeros((nr, na)), np.zeros((nr, nq))
    Zy, Za, Zq = np.zeros((len(sys_out), ny)), np.zeros((len(sys_out), na)), np.zeros((len(sys_out), nq))

    def source(link):
        if link.start_element is None:
            return "q", sys_in.index(link.start_connector)
        if (link.start_element, link.start_connector) in cmd_slots:
            return "a", cmd_slots[(link.start_element, link.start_connector)]
        b = blk[link.start_element]
        return "y", y_off[b.name] + b.outputs.index(link.start_connector)

    for link in system.links:
        kind, j = source(link)
        if link.end_element is None:
            rows = (Zy, Za, Zq)
            i = sys_out.index(link.end_connector)
        else:
            if link.end_element in ctrl_names:
                # Both the sampler and the controller's analog pass-through read a controller input.
                i = in_slots[(link.end_element, link.end_connector)]
                {"y": Sy, "a": Sa, "q": Sq}[kind][i, j] += link.factor
            b = blk[link.end_element]
            i = u_off[b.name] + b.inputs.index(link.end_connector)
            rows = (P, Ea, Eq)
        {"y": rows[0], "a": rows[1], "q": rows[2]}[kind][i, j] += link.factor
    # y = C x + D u, u = P y + Ea a + Eq q  ->  y = M (C x + D Ea a + D Eq q), M = (I - D P)^-1.
    try:
        M = np.linalg.inv(np.eye(ny) - Dbd @ P)
    except np.linalg.LinAlgError:
        raise NoLinearModelError(f"{system.structure.file}: the continuous components form a singular "
                                 "algebraic loop; the reference cannot be assembled") from None
    Cy, Dya, Dyq = M @ Cbd, M @ Dbd @ Ea, M @ Dbd @ Eq
    A = Abd + Bbd @ P @ Cy
    Ba = Bbd @ (P @ Dya + Ea)
    Bq = Bbd @ (P @ Dyq + Eq)
    Cr, Dra, Drq = Sy @ Cy, Sy @ Dya + Sa, Sy @ Dyq + Sq
    if np.any(np.abs(Dra) > 0):
        raise NoLinearModelError(f"{system.structure.file}: a controller input depends directly on its own "
                                 "command (no dynamics in between); the sample at the hold's jump is undefined")
    Cz, Dza, Dzq = Zy @ Cy, Zy @ Dya + Za, Zy @ Dyq + Zq
    plant = ContinuousPlant(A, Ba, Bq, Cr, Drq, Cz, Dza, Dzq, tuple(commands), tuple(sampled),
                            tuple(sys_in), tuple(sys_out))
    meta = dict(ctrl[5]) if ctrl else {}
    return SampledDataLoop(plant, ctrl[1] if ctrl else None, meta)
