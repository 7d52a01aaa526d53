"""Fixed-step FMI 2.0 co-simulation master (Jacobi and Gauss-Seidel, multi-rate, system connectors).

Coupling schemes and the delay they introduce (h = macro step, t_n = t0 + n h, n an integer counter):

* ``jacobi``: at t_n every component's inputs are set from the outputs all components had at t_n, then all
  components step t_n -> t_{n+1} (in any order), then all outputs are read. A component therefore holds
  the upstream value of t_n over its step, and the value it reads from an upstream output *at* t_{n+1} is
  the upstream output computed with inputs of t_n: along a chain of connections each connection adds one
  macro step of delay (source -> gain -> sink: the sink sees ``k * s(t_{n-1})`` at t_n).
* ``gauss_seidel``: components step one after another in an order computed from the connection graph;
  each sets its inputs just before its own step, so upstream outputs are current (already at t_{n+1}) and
  a chain in execution order has no delay (the sink sees ``k * s(t_n)`` at t_n). Connections against the
  order (feedback) keep the one-step delay of Jacobi. The order respects direct feedthrough from the
  modelDescription ``ModelStructure``: a loop of connections on which every output depends directly on
  the input is an algebraic loop and is refused with a :class:`WiringError` naming it.

Multi-rate: a component with step multiple k steps only when ``n % k == 0``, from t_n over ``k h``, with
the inputs of t_n; its outputs (those of t_{n+k}) are visible to the others from the next macro step on
and are held for k macro steps (as in libcosim's fixed-step algorithm with a decimation factor).

Connections carry ``end = factor * start + offset`` (SSP LinearTransformation, in the start connector's
unit), followed by the unit conversion implied by the SSD units of both ends.

Hot loop: one float64 signal vector holds every system input and every component output that is connected
or recorded. Each component has preallocated value-reference arrays and buffers per type
(:class:`orchestrator.fmu.Port`); inputs are gathered from the signal vector with ``numpy.take`` into the
ctypes buffer and passed in one fmi2SetReal call, outputs come back in one fmi2GetReal call. NaN/Inf is
checked once per macro step on the whole vector.
"""

from __future__ import annotations

import ctypes
import math
import time as _time
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from fmus.errors import DefinitionError, RotorcosimError
from fmus.rotor._threads import single_thread_blas
from orchestrator.errors import FmuDiscard, FmuStepError, SspError, WiringError
from orchestrator.fmu import FmuDescription, FmuInstance, Port, read_description, start_values
from orchestrator.results import CoSimResult, CsvWriter
from orchestrator.ssp import SystemStructure, read_ssp

__all__ = [
    "Link",
    "System",
    "load_system",
    "execution_order",
    "Master",
    "simulate",
    "n_steps_for",
    "SystemSimulator",
]

ALGORITHMS = ("jacobi", "gauss_seidel")
_KIND_TO_CAUSALITY = {
    "input": "input",
    "output": "output",
    "parameter": "parameter",
    "calculatedParameter": "calculatedParameter",
}
#: Rows buffered between two flushes of the result file.
FLUSH_ROWS = 1000
#: Ports up to this size are copied element-wise in the hot loop, larger ones with numpy.
SMALL_PORT = 8


def _dotted(element: str | None, connector: str) -> str:
    return connector if element is None else f"{element}.{connector}"


@dataclass(frozen=True)
class Link:
    """A checked connection: ``end = factor * start + offset`` (transformation and unit conversion)."""

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    type: str
    factor: float = 1.0
    offset: float = 0.0

    @property
    def start(self) -> str:
        """Dotted source name."""
        return _dotted(self.start_element, self.start_connector)

    @property
    def end(self) -> str:
        """Dotted destination name."""
        return _dotted(self.end_element, self.end_connector)


@dataclass(frozen=True)
class System:
    """A loaded system: SSP structure, FMU descriptions and checked links (no FMU instantiated yet)."""

    structure: SystemStructure
    descriptions: MappingProxyType
    links: tuple[Link, ...]

    @property
    def inputs(self) -> tuple[str, ...]:
        """System-level input connector names (driven by the caller)."""
        return tuple(c.name for c in self.structure.connectors if c.kind == "input")

    @property
    def outputs(self) -> tuple[str, ...]:
        """System-level output connector names."""
        return tuple(c.name for c in self.structure.connectors if c.kind == "output")

    @property
    def components(self) -> tuple[str, ...]:
        """Component names in SSD order."""
        return tuple(c.name for c in self.structure.components)

    def close(self) -> None:
        """Remove temporary files of the system (extracted ``.ssp``)."""
        self.structure.cleanup()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --------------------------------------------------------------------------------------------- wiring
def _unit_conversion(units, unit_from, unit_to, where: str) -> tuple[float, float]:
    """(a, b) with ``value_to = a * value_from + b``; WiringError if the units are incompatible."""
    if unit_from is None or unit_to is None or unit_from == unit_to:
        return 1.0, 0.0
    u1, u2 = units.get(unit_from), units.get(unit_to)
    if u1 is None or u2 is None or u1.exponents != u2.exponents:
        raise WiringError(
            f"{where}: unit mismatch {unit_from!r} -> {unit_to!r} (declare both in ssc:Units "
            "with the same base units for a conversion, or set suppressUnitConversion)"
        )
    return u1.factor / u2.factor, (u1.offset - u2.offset) / u2.factor


def _same_unit(units, a, b) -> bool:
    if a is None or b is None or a == b:
        return True
    ua, ub = units.get(a), units.get(b)
    return (
        ua is not None
        and ub is not None
        and (ua.exponents, ua.factor, ua.offset) == (ub.exponents, ub.factor, ub.offset)
    )


def _check_component_connectors(structure: SystemStructure, descriptions) -> dict:
    """Check each SSD component connector against its FMU; return {(comp, conn): (kind, type, unit)}."""
    info = {}
    for comp in structure.components:
        desc = descriptions[comp.name]
        for conn in comp.connectors:
            where = f"{structure.file}:{conn.line}: component {comp.name!r} connector {conn.name!r}"
            var = desc.variable(conn.name, component=comp.name)
            if conn.kind not in _KIND_TO_CAUSALITY:
                raise WiringError(f"{where}: connector kind {conn.kind!r} is not supported")
            if _KIND_TO_CAUSALITY[conn.kind] != var.causality:
                raise WiringError(
                    f"{where}: SSD kind {conn.kind!r} does not match the FMU causality {var.causality!r}"
                )
            if conn.type is not None and conn.type != var.type:
                raise WiringError(f"{where}: SSD type {conn.type} does not match the FMU type {var.type}")
            if not _same_unit(structure.units, conn.unit, var.unit):
                raise WiringError(f"{where}: SSD unit {conn.unit!r} does not match the FMU unit {var.unit!r}")
            info[(comp.name, conn.name)] = (conn.kind, var.type, conn.unit or var.unit)
    for conn in structure.connectors:
        if conn.kind not in ("input", "output"):
            raise WiringError(
                f"{structure.file}:{conn.line}: system connector {conn.name!r}: kind "
                f"{conn.kind!r} is not supported (system connectors are inputs or outputs)"
            )
        info[(None, conn.name)] = (conn.kind, conn.type or "Real", conn.unit)
    return info


def _check_links(structure: SystemStructure, info) -> tuple[Link, ...]:
    links, driven = [], {}
    names = {c.name for c in structure.components}
    for c in structure.connections:
        where = f"{structure.file}:{c.line}: connection {c.start} -> {c.end}"
        for element, connector in ((c.start_element, c.start_connector), (c.end_element, c.end_connector)):
            if element is not None and element not in names:
                raise SspError(f"{where}: no component {element!r}")
            if (element, connector) not in info:
                owner = "the system" if element is None else f"component {element!r}"
                raise SspError(f"{where}: {owner} has no connector {connector!r} in the SSD")
        kind_s, type_s, unit_s = info[(c.start_element, c.start_connector)]
        kind_e, type_e, unit_e = info[(c.end_element, c.end_connector)]
        start_ok = (kind_s in ("output", "calculatedParameter")) if c.start_element else kind_s == "input"
        end_ok = (kind_e == "input") if c.end_element else kind_e == "output"
        if not start_ok:
            raise WiringError(
                f"{where}: start {c.start!r} is a {kind_s}; a connection starts at a component "
                "output or a system input"
            )
        if not end_ok:
            raise WiringError(
                f"{where}: end {c.end!r} is a {kind_e}; a connection ends at a component input "
                "or a system output"
            )
        if type_s != type_e:
            raise WiringError(f"{where}: type mismatch {type_s} -> {type_e}")
        if (c.factor, c.offset) != (1.0, 0.0) and type_s != "Real":
            raise WiringError(f"{where}: a LinearTransformation needs Real connectors, not {type_s}")
        a, b = (
            (1.0, 0.0)
            if c.suppress_unit_conversion
            else _unit_conversion(structure.units, unit_s, unit_e, where)
        )
        if c.end in driven:
            raise WiringError(f"{where}: {c.end!r} is already driven by {driven[c.end]!r}")
        driven[c.end] = c.start
        links.append(
            Link(
                c.start_element,
                c.start_connector,
                c.end_element,
                c.end_connector,
                type_s,
                a * c.factor,
                a * c.offset + b,
            )
        )
    for name in (n for n in (x.name for x in structure.connectors if x.kind == "output") if n not in driven):
        raise WiringError(f"{structure.file}: system output {name!r} is not connected")
    return tuple(links)


def load_system(path, *, parameter_set: str | None = None, overrides=None) -> System:
    """Read an SSP system, read its FMUs' descriptions and check the wiring.

    Parameters
    ----------
    path : path-like
        ``.ssp`` archive, directory holding ``SystemStructure.ssd``, or the ``.ssd`` file.
    parameter_set : str, optional
        ``.ssv`` file, file stem or ParameterSet name applied over the SSD's bindings.
    overrides : dict, optional
        ``{"component.variable": value}`` applied last (``--param``).

    Returns
    -------
    System

    Raises
    ------
    SspError, WiringError, FmuError
    """
    structure = read_ssp(path, parameter_set=parameter_set, overrides=overrides)
    try:
        descriptions = {c.name: read_description(c.source, component=c.name) for c in structure.components}
        for comp in structure.components:
            start_values(descriptions[comp.name], comp.name, structure.parameters[comp.name])
        links = _check_links(structure, _check_component_connectors(structure, descriptions))
        system = System(structure, MappingProxyType(descriptions), links)
        execution_order(system, strict=False)
    except BaseException:
        structure.cleanup()
        raise
    return system


# ------------------------------------------------------------------------------------------- ordering
def _feedthrough_graph(system: System):
    """Component edges ``{(src, dst): hard}``; hard when dst's input feeds one of its outputs directly."""
    edges = {}
    for link in system.links:
        if link.start_element is None or link.end_element is None:
            continue
        ft = system.descriptions[link.end_element].feedthrough
        hard = any(link.end_connector in deps for deps in ft.values())
        key = (link.start_element, link.end_element)
        edges[key] = edges.get(key, False) or hard
    return edges


def _algebraic_loop(system: System) -> list[str] | None:
    """A cycle of output variables coupled through direct feedthrough, as dotted names, or None."""
    succ: dict[str, list[str]] = {}
    for link in system.links:
        if link.start_element is None or link.end_element is None:
            continue
        ft = system.descriptions[link.end_element].feedthrough
        for out, deps in ft.items():
            if link.end_connector in deps:
                succ.setdefault(link.start, []).append(f"{link.end_element}.{out}")
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in succ.get(node, ()):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in list(succ):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def execution_order(system: System, *, strict: bool = True) -> tuple[str, ...]:
    """Gauss-Seidel execution order of the components.

    Upstream components come first; a feedback loop is cut at a connection whose destination has no direct
    feedthrough (ties broken by SSD order).

    Parameters
    ----------
    strict : bool, optional
        If False, return the SSD order instead of raising when no valid order exists (Jacobi needs none).

    Raises
    ------
    WiringError
        An algebraic loop (names the variables on it) or a component-level loop of direct feedthrough.
    """
    comps = list(system.components)
    loop = _algebraic_loop(system)
    if loop:
        if not strict:
            return tuple(comps)
        raise WiringError(
            f"{system.structure.file}: algebraic loop through direct feedthrough: "
            f"{' -> '.join(loop)}; Gauss-Seidel cannot order it (break it with a component "
            "without direct feedthrough, or use the Jacobi scheme)"
        )
    edges = _feedthrough_graph(system)
    index = {c: i for i, c in enumerate(comps)}
    placed: list[str] = []
    remaining = set(comps)
    while remaining:
        preds = {c: {s for (s, d) in edges if d == c and s in remaining and s != c} for c in remaining}
        ready = [c for c in remaining if not preds[c]]
        if not ready:
            # Cut a feedback loop: among components of a source strongly-connected set, take one whose
            # unplaced predecessors all reach it through connections without direct feedthrough.
            reach = _reachability(remaining, edges)
            source = [
                c
                for c in remaining
                if not any(reach[(p, c)] and not reach[(c, p)] for p in remaining if p != c)
            ]
            ready = [c for c in source if not any(edges.get((p, c)) for p in preds[c])]
            if not ready:
                if not strict:
                    return tuple(comps)
                raise WiringError(
                    f"{system.structure.file}: components {sorted(source, key=index.get)} form a loop in "
                    "which every connection feeds an input with direct feedthrough; Gauss-Seidel cannot "
                    "order them"
                )
        pick = min(ready, key=index.get)
        placed.append(pick)
        remaining.discard(pick)
    return tuple(placed)


def _reachability(nodes, edges) -> dict:
    nodes = list(nodes)
    reach = {(a, b): (a, b) in edges for a in nodes for b in nodes}
    for k in nodes:
        for a in nodes:
            if reach[(a, k)]:
                for b in nodes:
                    if reach[(k, b)]:
                        reach[(a, b)] = True
    return reach


# --------------------------------------------------------------------------------------------- master
class _Plan:
    """Per-component hot-loop data: instance, ports, slots, transforms."""

    __slots__ = ("name", "inst", "k", "inputs", "outputs")

    def __init__(self, name, inst, k):
        self.name, self.inst, self.k = name, inst, k
        self.inputs = []  # (port, src slots, factor or None, offset or None, float scratch or None)
        self.outputs = []  # (port, dst slots)


class Master:
    """Fixed-step co-simulation master over a :class:`System`.

    Parameters
    ----------
    system : System
        From :func:`load_system`.
    step_size : float
        Macro step h [s].
    algorithm : {"jacobi", "gauss_seidel"}
        Coupling scheme (see the module docstring for the delays). ``"gauss-seidel"`` is accepted too.
    outputs : sequence of str, optional
        System output connectors returned by :meth:`system_outputs` and :meth:`run` (default: all).
    record : sequence of str, optional
        Extra variables (``"component.variable"`` or system connector names) for :meth:`sample`.

    Examples
    --------
    >>> with Master(system, step_size=1e-3) as m:   # doctest: +SKIP
    ...     m.initialize(0.0)
    ...     y = m.run(1000, inputs=u)               # u shape (1001, n_inputs)
    """

    def __init__(
        self, system: System, *, step_size: float, algorithm: str = "jacobi", outputs=None, record=None
    ):
        algorithm = algorithm.replace("-", "_")
        if algorithm not in ALGORITHMS:
            raise DefinitionError(
                None,
                "algorithm",
                f"unknown coupling algorithm {algorithm!r} (one of {', '.join(ALGORITHMS)})",
            )
        if not (step_size > 0 and math.isfinite(step_size)):
            raise DefinitionError(
                None, "step_size", f"step size must be a positive number, not {step_size!r}"
            )
        self.system, self.step_size, self.algorithm = system, float(step_size), algorithm
        self.order = execution_order(system, strict=algorithm == "gauss_seidel")
        self._links_to = {link.end: link for link in system.links}
        self._slots: dict[str, int] = {name: i for i, name in enumerate(system.inputs)}
        self._n_inputs = len(system.inputs)
        comps = {c.name: c for c in system.structure.components}
        self._plans = {}
        for name in self.order:
            inst = FmuInstance(system.descriptions[name], name, parameters=system.structure.parameters[name])
            self._plans[name] = _Plan(name, inst, comps[name].step_multiple)
        self._reads: dict[str, list] = {name: [] for name in self.order}
        for link in system.links:
            self._source_slot(link.start)
        self.output_names = tuple(outputs) if outputs is not None else system.outputs
        for name in self.output_names:
            if name not in system.outputs:
                raise WiringError(
                    f"{system.structure.file}: {name!r} is not a system output "
                    f"(outputs: {', '.join(system.outputs)})"
                )
        self._out_probe = self._probe(self.output_names)
        self.record_names = tuple(record) if record is not None else self.output_names
        self._rec_probe = self._probe(self.record_names)
        self._build_ports()
        # Signal vector: a ctypes array (fast scalar access) with a numpy view (vector access).
        self._csig = (ctypes.c_double * max(len(self._slots), 1))()
        self.signals = np.ctypeslib.as_array(self._csig)[: len(self._slots)]
        self._plan_list = [self._plans[n] for n in self.order]
        self._acc = [0.0] * len(self._plan_list)
        # Which components step at macro step n: the pattern repeats with the lcm of the multiples.
        self._period = math.lcm(*[p.k for p in self._plan_list]) if self._plan_list else 1
        self._schedule = [
            [(i, p) for i, p in enumerate(self._plan_list) if m % p.k == 0] for m in range(self._period)
        ]
        self._n = 0
        self._t0 = 0.0
        self._initialized = False

    # ---------------------------------------------------------------------------------------- set-up
    def _source_slot(self, dotted: str) -> int:
        """Slot of a signal source (system input or component variable read after each step)."""
        if dotted not in self._slots:
            comp, var = self._split(dotted)
            self._slots[dotted] = len(self._slots)
            self._reads[comp].append(var)
        return self._slots[dotted]

    def _split(self, dotted: str) -> tuple[str, str]:
        for comp in sorted(self._plans, key=len, reverse=True):
            if dotted.startswith(comp + "."):
                var = dotted[len(comp) + 1 :]
                self.system.descriptions[comp].variable(var, component=comp)
                return comp, var
        raise WiringError(
            f"{self.system.structure.file}: {dotted!r} is neither a system connector nor 'component.variable'"
        )

    def _probe(self, names):
        """(slots, factor, offset) arrays so that values = signals[slots] * factor + offset."""
        entries = []
        for name in names:
            link = self._links_to.get(name)
            if name in self._slots and name in self.system.inputs:
                entries.append((self._slots[name], 1.0, 0.0))
            elif link is not None:
                entries.append((self._source_slot(link.start), link.factor, link.offset))
            else:
                entries.append((self._source_slot(name), 1.0, 0.0))
        slots = [e[0] for e in entries]
        factor, offset = np.array([e[1] for e in entries]), np.array([e[2] for e in entries])
        identity = bool(np.all(factor == 1.0) and np.all(offset == 0.0))
        return np.array(slots, dtype=np.intp), (None if identity else factor), (None if identity else offset)

    def _build_ports(self) -> None:
        for name, plan in self._plans.items():
            desc: FmuDescription = self.system.descriptions[name]
            by_type: dict[str, list] = {}
            for var in self._reads[name]:
                by_type.setdefault(desc.variables[var].type, []).append(var)
            for type_, names in by_type.items():
                if type_ == "String":
                    raise WiringError(
                        f"component {name!r}: String variables {names} cannot be connected or recorded"
                    )
                port = Port(type_, [desc.variables[v] for v in names])
                dst = np.array([self._slots[f"{name}.{v}"] for v in names], dtype=np.intp)
                plan.outputs.append((port, dst))
            links = [ln for ln in self.system.links if ln.end_element == name]
            for type_ in ("Real", "Integer", "Boolean"):
                group = [ln for ln in links if ln.type == type_]
                if not group:
                    continue
                port = Port(type_, [desc.variables[ln.end_connector] for ln in group])
                src = np.array([self._slots[ln.start] for ln in group], dtype=np.intp)
                factor = np.array([ln.factor for ln in group])
                offset = np.array([ln.offset for ln in group])
                identity = bool(np.all(factor == 1.0) and np.all(offset == 0.0))
                scratch = None if type_ == "Real" else np.zeros(len(group))
                plan.inputs.append(
                    (port, src, None if identity else factor, None if identity else offset, scratch)
                )

    # ------------------------------------------------------------------------------------ life cycle
    @property
    def time(self) -> float:
        """Current communication point t0 + n h [s]."""
        return self._t0 + self._n * self.step_size

    @property
    def n(self) -> int:
        """Number of macro steps completed since :meth:`initialize`."""
        return self._n

    def initialize(self, start_time: float = 0.0, *, stop_time: float | None = None) -> None:
        """Instantiate (if needed) and initialize every FMU, then propagate outputs to inputs.

        Start values are applied in FMI order, inputs are set in initialization mode from the outputs
        already available (in execution order) and, after fmi2ExitInitializationMode, once more.
        """
        self._t0, self._n = float(start_time), 0
        for plan in self._plan_list:
            plan.inst.setup(self._t0, stop_time=stop_time)
        self._compile()
        self._propagate()
        for plan in self._plan_list:
            plan.inst.exit_initialization()
        self._propagate()
        self._check_finite(self._t0, " (at initialization)")
        self._initialized = True

    def _compile(self) -> None:
        """Flatten the per-component data into tuples of bound functions for :meth:`step`.

        Done at every :meth:`initialize`, since handles and library functions change on re-instantiation.
        Ports of up to :data:`SMALL_PORT` variables are copied element by element between the ctypes
        buffers and the signal vector (cheaper than numpy calls for a few values); larger ones use
        ``numpy.take``/``put``.
        """
        compiled = []
        for i, plan in enumerate(self._plan_list):
            inst = plan.inst
            ins, outs = [], []
            for port, src, factor, offset, _ in plan.inputs:
                if not port.n:
                    continue
                f = np.ones(port.n) if factor is None else factor
                o = np.zeros(port.n) if offset is None else offset
                small = port.n <= SMALL_PORT
                pairs = (
                    tuple((j, int(src[j]), float(f[j]), float(o[j])) for j in range(port.n))
                    if small
                    else None
                )
                ins.append(
                    (
                        inst.set[port.type],
                        port.vr,
                        port.c_n,
                        port.buffer,
                        port.type,
                        pairs,
                        src,
                        port.values,
                        factor,
                        offset,
                    )
                )
            for port, dst in plan.outputs:
                if not port.n:
                    continue
                pairs = tuple((j, int(dst[j])) for j in range(port.n)) if port.n <= SMALL_PORT else None
                outs.append(
                    (inst.get[port.type], port.vr, port.c_n, port.buffer, port.type, pairs, dst, port.values)
                )
            compiled.append((i, plan.k, inst, inst.handle, inst.do_step, tuple(ins), tuple(outs)))
        self._compiled = compiled
        self._cschedule = [[compiled[i] for i, _ in active] for active in self._schedule]

    def _push(self, entry, t) -> None:
        csig, sig = self._csig, self.signals
        inst, handle = entry[2], entry[3]
        for fset, vr, c_n, buf, type_, pairs, src, values, factor, offset in entry[5]:
            if pairs is not None:
                if type_ == "Real":
                    for j, k, f, o in pairs:
                        buf[j] = csig[k] * f + o
                else:
                    for j, k, _, _ in pairs:
                        buf[j] = int(csig[k])
            elif type_ == "Real":
                sig.take(src, out=values)
                if factor is not None:
                    values *= factor
                    values += offset
            else:
                values[:] = sig[src]
            status = fset(handle, vr, c_n, buf)
            if status:
                inst.check(status, f"fmi2Set{type_}", t)

    def _pull(self, entry, t) -> None:
        csig, sig = self._csig, self.signals
        inst, handle = entry[2], entry[3]
        for fget, vr, c_n, buf, type_, pairs, dst, values in entry[6]:
            status = fget(handle, vr, c_n, buf)
            if status:
                inst.check(status, f"fmi2Get{type_}", t)
            if pairs is not None:
                for j, k in pairs:
                    csig[k] = buf[j]
            else:
                sig.put(dst, values)

    def _propagate(self) -> None:
        for entry in self._compiled:
            self._push(entry, self._t0)
            self._pull(entry, self._t0)

    def step(self, inputs=None) -> None:
        """Advance every component from t_n to t_{n+1} (components with multiple k every k-th step).

        Parameters
        ----------
        inputs : ndarray, shape (n_inputs,), optional
            System input values at t_{n+1} (default: hold the current ones). Like the output of an upstream
            component, Jacobi gives the components the values of t_n over the step and Gauss-Seidel those of
            t_{n+1}.

        Raises
        ------
        FmuStepError
            fmi2Error/fmi2Fatal or non-finite outputs, naming component, connector and time.
        FmuDiscard
            A component discarded the step; the master stays at t_n.
        """
        n, h = self._n, self.step_size
        t = self._t0 + n * h
        acc, clock, push, pull = self._acc, _time.perf_counter, self._push, self._pull
        active = self._cschedule[n % self._period]
        if self.algorithm == "jacobi":
            for entry in active:
                push(entry, t)
            if inputs is not None:
                self.signals[: self._n_inputs] = inputs
            for entry in active:
                t1 = clock()
                status = entry[4](entry[3], t, entry[1] * h, 1)
                acc[entry[0]] += clock() - t1
                if status:
                    entry[2].check(status, "fmi2DoStep", t)
            t_end = t + h
            for entry in active:
                pull(entry, t_end)
        else:
            if inputs is not None:
                self.signals[: self._n_inputs] = inputs
            for entry in active:
                push(entry, t)
                t1 = clock()
                status = entry[4](entry[3], t, entry[1] * h, 1)
                acc[entry[0]] += clock() - t1
                if status:
                    entry[2].check(status, "fmi2DoStep", t)
                pull(entry, t + h)
        if not math.isfinite(np.add.reduce(self.signals)):
            self._check_finite(t + h, f" (after the step from t={t:.9g} s)")
        self._n = n + 1

    def _check_finite(self, at_time: float, context: str = "") -> None:
        bad = np.flatnonzero(~np.isfinite(self.signals))
        if bad.size:
            name = next(k for k, v in self._slots.items() if v == bad[0])
            what = (
                f"system input {name!r}"
                if name in self.system.inputs
                else "component {!r}, connector {!r}".format(*self._split(name))
            )
            raise FmuStepError(f"{what} is {self.signals[bad[0]]} at t={at_time:.9g} s{context}")

    def set_system_inputs(self, values) -> None:
        """Set the system-level inputs at the current communication point (order of :attr:`System.inputs`).

        Call it before :meth:`initialize` for the initial values; during a run prefer ``step(inputs)``,
        which applies the values of t_{n+1} with the timing of the coupling scheme.
        """
        self.signals[: self._n_inputs] = values

    def _gather(self, probe, out) -> np.ndarray:
        slots, factor, offset = probe
        self.signals.take(slots, out=out)  # the method: a third of np.take's overhead
        if factor is not None:
            out *= factor
            out += offset
        return out

    def system_outputs(self) -> np.ndarray:
        """Current values of the system outputs (order of ``outputs``), shape (n_out,)."""
        return self._gather(self._out_probe, np.empty(len(self.output_names)))

    def sample(self, out: np.ndarray) -> np.ndarray:
        """Write the current values of the ``record`` variables into ``out`` (shape (n_record,))."""
        return self._gather(self._rec_probe, out)

    def run(self, n_steps: int, *, inputs=None) -> np.ndarray:
        """Run ``n_steps`` macro steps; return the system outputs at every communication point.

        Parameters
        ----------
        n_steps : int
        inputs : ndarray, shape (n_steps + 1, n_inputs), optional
            ``inputs[i]`` is applied at communication point i (row 0 before the first step).

        Returns
        -------
        ndarray, shape (n_steps + 1, n_outputs)
            Row 0 holds the outputs at the current time, row i those after i steps.
        """
        if not self._initialized:
            self.initialize(self._t0)
        out = np.empty((n_steps + 1, len(self.output_names)))
        if inputs is not None:
            inputs = np.asarray(inputs, dtype=float).reshape(n_steps + 1, self._n_inputs)
            self.set_system_inputs(inputs[0])
        gather, probe = self._gather, self._out_probe
        gather(probe, out[0])
        step = self.step
        for i in range(1, n_steps + 1):
            step(None if inputs is None else inputs[i])
            gather(probe, out[i])
        return out

    def timing(self) -> dict[str, float]:
        """Wall time spent in fmi2DoStep per component since construction [s]."""
        return {plan.name: self._acc[i] for i, plan in enumerate(self._plan_list)}

    def reset(self) -> None:
        """fmi2Reset every FMU; call :meth:`initialize` again to start a new run (parameters re-applied)."""
        for plan in self._plan_list:
            plan.inst.reset()
        self.signals[:] = 0.0
        self._n, self._initialized = 0, False

    def close(self) -> None:
        """Terminate and free every FMU instance (errors while terminating do not stop the others)."""
        first = None
        for plan in self._plan_list:
            try:
                if self._initialized:
                    plan.inst.terminate()
            except RotorcosimError as exc:
                first = first or exc
            finally:
                plan.inst.free()
        self._initialized = False
        if first is not None:
            raise first

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        try:
            self.close()
        except RotorcosimError:
            if exc_type is None:
                raise


# ------------------------------------------------------------------------------------------ simulate
def n_steps_for(start_time: float, stop_time: float, step_size: float) -> int:
    """Number of macro steps from start to stop; DefinitionError unless it is an integer (to 1e-9)."""
    span = (stop_time - start_time) / step_size
    n = round(span)
    if n < 1 or abs(span - n) > 1e-9 * max(1.0, abs(span)):
        raise DefinitionError(
            None,
            "stop_time",
            f"stop time {stop_time} - start time {start_time} is not a "
            f"positive whole number of steps of {step_size} s",
        )
    return int(n)


def _input_matrix(system: System, inputs, time: np.ndarray) -> np.ndarray:
    u = np.zeros((len(time), len(system.inputs)))
    for name, value in (inputs or {}).items():
        if name not in system.inputs:
            raise WiringError(
                f"{system.structure.file}: {name!r} is not a system input "
                f"(inputs: {', '.join(system.inputs) or 'none'})"
            )
        column = value(time) if callable(value) else value
        column = np.asarray(column, dtype=float)
        if column.shape != time.shape:
            raise DefinitionError(
                None,
                f"inputs[{name!r}]",
                f"expected {len(time)} values (n_steps + 1), got shape {column.shape}",
            )
        u[:, system.inputs.index(name)] = column
    return u


def simulate(
    system: System,
    *,
    stop_time: float,
    step_size: float,
    algorithm: str = "jacobi",
    start_time: float = 0.0,
    inputs=None,
    record=None,
    result_file=None,
    progress: bool = False,
) -> CoSimResult:
    """Run one co-simulation from ``start_time`` to ``stop_time``.

    Parameters
    ----------
    system : System
    stop_time, step_size, start_time : float
        [s]; (stop - start) must be a whole number of steps.
    algorithm : {"jacobi", "gauss_seidel"}
    inputs : dict, optional
        System input name -> callable ``f(t) -> array`` (t shape (n_steps + 1,)) or array of that length;
        value i is applied at communication point i. Inputs not given are 0.
    record : sequence of str, optional
        Variables to record (default: all system outputs).
    result_file : path-like, optional
        CSV written while running (flushed every :data:`FLUSH_ROWS` rows): after an error it holds the
        rows up to the last completed communication point, and the error message says so.
    progress : bool, optional
        Show a tqdm progress bar.

    Returns
    -------
    CoSimResult
        ``stopped_early`` is set (and the rows end at the last completed point) if an FMU discarded a step.
    """
    n_steps = n_steps_for(start_time, stop_time, step_size)
    time = start_time + np.arange(n_steps + 1) * step_size
    u = _input_matrix(system, inputs, time)
    stopped = None
    with Master(system, step_size=step_size, algorithm=algorithm, record=record) as master:
        names = master.record_names
        rows = np.zeros((n_steps + 1, len(names)))
        writer = CsvWriter(result_file, names) if result_file is not None else None
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n_steps, unit="step", mininterval=0.5)
        flushed = 0
        wall0 = _time.perf_counter()
        # The FMUs' small dense mat-vecs run in this process: BLAS threads only synchronize (the environment
        # limit of orchestrator/__init__.py is too late when numpy was imported first; 17x slower on 2 cores).
        blas = single_thread_blas()
        blas.__enter__()
        try:
            master.set_system_inputs(u[0])
            master.initialize(start_time, stop_time=stop_time)
            master.sample(rows[0])
            step, sample = master.step, master.sample
            for n in range(1, n_steps + 1):
                step(u[n])
                sample(rows[n])
                if writer is not None and n - flushed >= FLUSH_ROWS:
                    writer.write(time[flushed : n + 1], rows[flushed : n + 1])
                    flushed = n + 1
                if bar is not None and n % 1000 == 0:
                    bar.update(1000)
        except FmuDiscard as exc:
            stopped = f"{exc}; stopped at t={master.time:.9g} s"
        except (FmuStepError, RotorcosimError) as exc:
            if writer is not None:
                done = master.n + 1 if master._initialized else 0
                writer.write(time[flushed:done], rows[flushed:done])
                writer.close()
                where = (f"results up to t={time[done - 1]:.9g} s are in {writer.path}" if done
                         else f"no results were written to {writer.path}")
                raise type(exc)(f"{exc}; {where}") from exc
            raise
        finally:
            blas.__exit__(None, None, None)
            if bar is not None:
                bar.close()
        wall = _time.perf_counter() - wall0
        done = master.n + 1
        if writer is not None:
            writer.write(time[flushed:done], rows[flushed:done])
            writer.close()
        timing = master.timing()
    return CoSimResult(
        time=time[:done],
        names=tuple(names),
        values=rows[:done],
        step_time=MappingProxyType(timing),
        wall_time=wall,
        stopped_early=stopped,
        result_file=None if result_file is None else Path(result_file),
    )


# ------------------------------------------------------------------------------- experiment adapter
_MASTERS: dict[tuple, tuple[System, Master]] = {}


@dataclass(frozen=True, eq=False)
class SystemSimulator:
    """The experiments' simulator protocol (:mod:`orchestrator.experiments.simulator`) over an SSP system.

    ``sim(inputs, *, step_size, n_steps, outputs) -> {output: ndarray (n_steps + 1,)}``; system inputs not
    given are 0. Picklable (it holds only the path and options); each process keeps one loaded system and
    master per (options, step size, outputs) and reuses it through fmi2Reset, so a sweep of many short
    runs pays FMU loading once per worker.

    Attributes
    ----------
    path : str
        System path (as for :func:`load_system`).
    parameter_set : str or None
    overrides : tuple of (name, value)
    algorithm : {"jacobi", "gauss_seidel"}
    """

    path: str
    parameter_set: str | None = None
    overrides: tuple = ()
    algorithm: str = "jacobi"

    def _system(self) -> System:
        return load_system(self.path, parameter_set=self.parameter_set, overrides=dict(self.overrides))

    @property
    def inputs(self) -> tuple[str, ...]:
        """System input connector names."""
        with self._system() as system:
            return system.inputs

    @property
    def outputs(self) -> tuple[str, ...]:
        """System output connector names."""
        with self._system() as system:
            return system.outputs

    def __call__(self, inputs, *, step_size: float, n_steps: int, outputs) -> dict[str, np.ndarray]:
        key = (
            self.path,
            self.parameter_set,
            self.overrides,
            self.algorithm,
            float(step_size),
            tuple(outputs),
        )
        if key not in _MASTERS:
            system = self._system()
            _MASTERS[key] = (
                system,
                Master(system, step_size=step_size, algorithm=self.algorithm, outputs=tuple(outputs)),
            )
        system, master = _MASTERS[key]
        time = np.arange(n_steps + 1) * step_size
        u = _input_matrix(system, inputs, time)
        if master.n or master._initialized:
            master.reset()
        master.set_system_inputs(u[0])
        master.initialize(0.0, stop_time=float(time[-1]))
        y = master.run(n_steps, inputs=u)
        return {name: y[:, i].copy() for i, name in enumerate(outputs)}
