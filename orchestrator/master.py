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
unit), followed by the unit conversion implied by the SSD units of both ends. An Integer or Boolean connection
to a component input may carry an ssc:Integer/BooleanMappingTransformation instead: the input gets
``table[start]`` (looked up at every fmi2Set*), and a value the table does not list stops the run naming the
connection and the value.

String signals (FMU String outputs to String inputs, String system inputs and outputs, recorded String
variables) are Python ``str`` in the list :attr:`Master.strings`, moved with fmi2GetString/fmi2SetString after
the float signals of the same component, with the timing of Real signals under both schemes.

Hot loop: one float64 signal vector holds every system input and every component output that is connected
or recorded. Each component has preallocated value-reference arrays and buffers per type
(:class:`orchestrator.fmu.Port`); inputs are gathered from the signal vector with ``numpy.take`` into the
ctypes buffer and passed in one fmi2SetReal call, outputs come back in one fmi2GetReal call. NaN/Inf is
checked once per macro step on the whole vector. When every FMU is called through ctypes (in this process),
:meth:`Master.step` and :meth:`Master.run` run the same calls and arithmetic in the compiled stepping kernel
(:mod:`orchestrator.kernel`), bit for bit; ``Master(kernel=False)`` or ``ROTORCOSIM_KERNEL=0`` keeps Python.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import time as _time
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from fmus.errors import DefinitionError, RotorcosimError
from fmus.rotor._threads import single_thread_blas
from orchestrator.errors import FmuDiscard, FmuStepError, SspError, WiringError
from orchestrator.fmu import FmuDescription, FmuInstance, Port, read_description, start_values
from orchestrator.kernel import compile_plan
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
#: Wall time between two flushes of the result file [s] (and always at the end of a run).
FLUSH_SECONDS = 0.5
#: Largest number of steps :func:`simulate` hands :meth:`Master.advance` at once.
MAX_CHUNK_STEPS = 65536
#: Most macro steps one run may have (a larger count is refused before anything is allocated).
MAX_STEPS = 100_000_000
#: Largest in-memory result (rows x recorded variables x 8 bytes) of :func:`simulate` [bytes].
MAX_RESULT_BYTES = 2 * 1024**3
#: Ports up to this size are copied element-wise in the hot loop, larger ones with numpy.
SMALL_PORT = 8


def _dotted(element: str | None, connector: str) -> str:
    return connector if element is None else f"{element}.{connector}"


@dataclass(frozen=True)
class Link:
    """A checked connection: ``end = factor * start + offset`` (transformation and unit conversion), or for
    an Integer/Boolean connection with a mapping table ``end = table[start]``."""

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    type: str
    factor: float = 1.0
    offset: float = 0.0
    #: ssc:Integer/BooleanMappingTransformation as ((source, target), ...) in signal-vector values (0/1 for
    #: Boolean), empty without one; ``line`` of the connection in the SSD (messages).
    table: tuple = ()
    line: int | None = None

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
        table = _signal_table(c, type_s, where) if c.table_type is not None else ()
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
                table,
                c.line,
            )
        )
    for name in (n for n in (x.name for x in structure.connectors if x.kind == "output") if n not in driven):
        raise WiringError(f"{structure.file}: system output {name!r} is not connected")
    return tuple(links)


def _signal_table(c, type_: str, where: str) -> tuple:
    """The mapping table of signal connection ``c`` as float pairs (the master moves Integer and Boolean
    signals as float64); SspError for a table the master does not apply."""
    what = f"{where}: ssc:{c.table_type}MappingTransformation on a signal connection is not supported"
    if c.end_element is None:
        raise SspError(f"{what} when it ends at a system output (tables apply on connections to component inputs)")
    if c.table_type == "Enumeration":
        raise SspError(f"{what} (Enumeration signals move as their integer values; use an "
                       "ssc:IntegerMappingTransformation of those values)")
    if c.table_type != type_:
        raise SspError(f"{what} between {type_} connectors (it maps {c.table_type} values)")
    return tuple((float(src), float(dst)) for src, dst in c.table)


def _show(type_: str, value: float) -> str:
    """An Integer/Boolean signal value as the SSD writes it (messages)."""
    return ("true" if value else "false") if type_ == "Boolean" else str(int(value))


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


def is_sampled(system: System, name: str) -> bool:
    """Whether component ``name`` is a sampled-data component: its FMU's modelDescription carries the
    VendorAnnotation ``<Tool name="org.rotorcosim"><SampledData/></Tool>`` (the project's controller) or the
    SSD declares it (``<rc:Step sampled="true"/>`` on the component, for third-party FMUs)."""
    comp = system.structure.component(name)
    if getattr(comp, "sampled", False):
        return True
    return _vendor_sampled(system.descriptions[name].unzip_dir / "modelDescription.xml")


@functools.lru_cache(maxsize=256)
def _vendor_sampled(xml: Path) -> bool:
    from orchestrator.safety import parse_xml

    try:
        root = parse_xml(xml).getroot()
    except Exception:  # noqa: BLE001 - read_description already parsed it; an unreadable one is not sampled
        return False
    return any(tool.get("name") == "org.rotorcosim" and tool.find("SampledData") is not None
               for tool in root.iterfind("VendorAnnotations/Tool"))


def check_sampled_steps(system: System, step_size: float) -> None:
    """Refuse a macro step that does not divide a sampled component's ``sample_period``, before any FMU runs.

    The sampled controller accepts any step (it samples every ``t_k`` inside the step from the inputs set
    before it), but with ``h != Ts / N`` it samples at varying phases of the steps and, for ``h > Ts``,
    several times from one held input: not the fixed-rate loop that the declared timing, the analytic model
    and ``check-coupling`` describe. Components without a ``sample_period`` parameter (a third-party sampled
    FMU) are not checked: their period is not known here.

    Raises
    ------
    DefinitionError
        Naming the SSD, the component's ``sample_period`` and the steps ``Ts / N`` nearest the one given.
    """
    for comp in system.structure.components:
        var = system.descriptions[comp.name].variables.get("sample_period")
        if var is None or not is_sampled(system, comp.name):
            continue
        pv = system.structure.parameters.get(comp.name, {}).get("sample_period")
        try:
            Ts = float(getattr(pv, "value", pv) if pv is not None else var.start)
        except (TypeError, ValueError):
            continue  # no usable period: the FMU's own check names it at initialization
        h = float(step_size) * comp.step_multiple
        if not (math.isfinite(Ts) and Ts > 0):
            continue
        n = Ts / h
        if round(n) >= 1 and abs(n - round(n)) <= 1e-9 * n:
            continue
        steps = sorted({Ts / max(1, math.floor(n)), Ts / max(1, math.ceil(n))}, reverse=True)
        what = f"the macro step {h:g} s" if comp.step_multiple == 1 else (
            f"its step {comp.step_multiple} x {float(step_size):g} s = {h:g} s")
        use = " or ".join(f"{x / comp.step_multiple:g}" for x in steps)
        raise DefinitionError(
            system.structure.file, f"{comp.name}.sample_period",
            f"{what} does not divide the sampling period Ts = {Ts:g} s of sampled component {comp.name!r}; "
            f"use a step Ts/N: {use} s (or change {comp.name}.sample_period)")


def execution_order(system: System, *, strict: bool = True) -> tuple[str, ...]:
    """Gauss-Seidel execution order of the components.

    An explicit order declared in the SSD (``<rc:Step order="a b c"/>`` on the DefaultExperiment) is used
    as given. Otherwise sampled-data components (:func:`is_sampled`) come first, in SSD order: they sample
    their inputs at the start of the step, whatever their sources do in it (docs/master.md, sampled-data
    convention). Then upstream components come first; a feedback loop is cut at a connection whose
    destination has no direct feedthrough (ties broken by SSD order).

    Parameters
    ----------
    strict : bool, optional
        If False, return the SSD order instead of raising when no valid order exists (Jacobi needs none).

    Raises
    ------
    WiringError
        An algebraic loop (names the variables on it) or a component-level loop of direct feedthrough.
    """
    declared = getattr(system.structure, "order", None)
    if declared:
        return tuple(declared)
    first = [c for c in system.components if is_sampled(system, c)]
    comps = [c for c in system.components if c not in first]
    loop = _algebraic_loop(system)
    if loop:
        if not strict:
            return tuple(first + comps)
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
                    return tuple(first + comps)
                raise WiringError(
                    f"{system.structure.file}: components {sorted(source, key=index.get)} form a loop in "
                    "which every connection feeds an input with direct feedthrough; Gauss-Seidel cannot "
                    "order them"
                )
        pick = min(ready, key=index.get)
        placed.append(pick)
        remaining.discard(pick)
    return tuple(first + placed)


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
    kernel : bool, optional
        Run :meth:`step` and :meth:`run` in the compiled stepping kernel (:mod:`orchestrator.kernel`: the
        same calls and arithmetic in C, results equal bit for bit). Default None: used when every FMU is
        called through ctypes (in-process) and ``ROTORCOSIM_KERNEL`` is not ``0``; False: the Python
        path; True: required (FmuStepError at :meth:`initialize` if it cannot be used). A system with String
        signals or mapping tables on signal connections always runs in the Python path (their values are
        Python objects); the others do not pay for these features.

    Examples
    --------
    >>> with Master(system, step_size=1e-3) as m:   # doctest: +SKIP
    ...     m.initialize(0.0)
    ...     y = m.run(1000, inputs=u)               # u shape (1001, n_inputs)
    """

    def __init__(
        self, system: System, *, step_size: float, algorithm: str = "jacobi", outputs=None, record=None,
        kernel: bool | None = None,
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
        check_sampled_steps(system, self.step_size)  # before any FMU is instantiated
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
        # String signals live apart from the float64 vector, in the list ``strings`` (slots in _str_slots); a
        # String system input keeps an unused float slot too, so the order of System.inputs stays the index.
        self.string_input_names = tuple(n for n in system.inputs if self._is_string(n))
        self._str_slots: dict[str, int] = {name: i for i, name in enumerate(self.string_input_names)}
        self._str_reads: dict[str, list] = {name: [] for name in self.order}
        for link in system.links:
            (self._string_slot if link.type == "String" else self._source_slot)(link.start)
        outputs = tuple(outputs) if outputs is not None else system.outputs
        for name in outputs:
            if name not in system.outputs:
                raise WiringError(
                    f"{system.structure.file}: {name!r} is not a system output "
                    f"(outputs: {', '.join(system.outputs)})"
                )
        self.output_names = tuple(n for n in outputs if not self._is_string(n))
        self.string_output_names = tuple(n for n in outputs if self._is_string(n))
        self._out_probe = self._probe(self.output_names)
        self._str_out_probe = self._string_probe(self.string_output_names)
        record = tuple(record) if record is not None else outputs
        self.record_names = tuple(n for n in record if not self._is_string(n))
        self.string_record_names = tuple(n for n in record if self._is_string(n))
        self._rec_probe = self._probe(self.record_names)
        self._str_rec_probe = self._string_probe(self.string_record_names)
        self._build_ports()
        self.strings = [""] * len(self._str_slots)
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
        # Compiled stepping kernel (orchestrator/kernel): None = automatic, set up at each initialize.
        self._kernel_option, self._kernel = kernel, None
        # Breadcrumb [rows ready, call code, t of the step, spare]: written before each fmi2 call batch so
        # that a process watching this one (orchestrator.isolation) can name the component and call that
        # crashed or hung. Call code 3 i + {0 fmi2Set*, 1 fmi2DoStep, 2 fmi2Get*}, i in _plan_list order.
        self.crumb = (ctypes.c_double * 4)(-1.0, -1.0, float("nan"), 0.0)
        from orchestrator.isolation import process_crumb

        self._process_crumb = process_crumb()  # a guarded sweep point in a worker: its file-backed crumb
        if self._process_crumb is not None:
            self.crumb = self._process_crumb.values

    # ---------------------------------------------------------------------------------------- set-up
    def _source_slot(self, dotted: str) -> int:
        """Slot of a signal source (system input or component variable read after each step)."""
        if dotted not in self._slots:
            comp, var = self._split(dotted)
            self._slots[dotted] = len(self._slots)
            self._reads[comp].append(var)
        return self._slots[dotted]

    def _is_string(self, dotted: str) -> bool:
        """Whether ``dotted`` (a system connector or ``component.variable``) is of type String."""
        conn = self.system.structure.connector(dotted)
        if conn is not None:
            return conn.type == "String"
        comp, var = self._split(dotted)
        return self.system.descriptions[comp].variables[var].type == "String"

    def _string_slot(self, dotted: str) -> int:
        """Index in :attr:`strings` of a String source (system input or component variable)."""
        if dotted not in self._str_slots:
            comp, var = self._split(dotted)
            self._str_slots[dotted] = len(self._str_slots)
            self._str_reads[comp].append(var)
        return self._str_slots[dotted]

    def _string_probe(self, names) -> tuple[int, ...]:
        """Indices in :attr:`strings` of String names (String connections carry no transformation)."""
        slots = []
        for name in names:
            link = self._links_to.get(name)
            if name in self._str_slots and name in self.system.inputs:
                slots.append(self._str_slots[name])
            else:
                slots.append(self._string_slot(link.start if link is not None else name))
        return tuple(slots)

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
        self._string_io: dict[str, tuple] = {}  # component -> (in vrs, src slots, out vrs, dst slots)
        self._table_io: dict[str, list] = {}  # component -> [(type, [vr], src slot, {source: target}, Link)]
        for name, plan in self._plans.items():
            desc: FmuDescription = self.system.descriptions[name]
            by_type: dict[str, list] = {}
            for var in self._reads[name]:
                by_type.setdefault(desc.variables[var].type, []).append(var)
            for type_, names in by_type.items():
                port = Port(type_, [desc.variables[v] for v in names])
                dst = np.array([self._slots[f"{name}.{v}"] for v in names], dtype=np.intp)
                plan.outputs.append((port, dst))
            links = [ln for ln in self.system.links if ln.end_element == name]
            tabled = [ln for ln in links if ln.table]
            if tabled:  # set one by one after the lookup (see _push_extra), not in the batched ports
                links = [ln for ln in links if not ln.table]
                self._table_io[name] = [
                    (ln.type, [desc.variables[ln.end_connector].vr], self._slots[ln.start], dict(ln.table), ln)
                    for ln in tabled
                ]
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
            group = [ln for ln in links if ln.type == "String"]
            reads = self._str_reads[name]
            if group or reads:
                self._string_io[name] = (
                    [desc.variables[ln.end_connector].vr for ln in group],
                    [self._str_slots[ln.start] for ln in group],
                    [desc.variables[v].vr for v in reads],
                    [self._str_slots[f"{name}.{v}"] for v in reads],
                )
        if self._string_io or self._table_io:
            # Only a system with String signals or mapping tables pays for them: these shadow the plain methods.
            self._push, self._pull = self._push_extra, self._pull_extra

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
        if self._process_crumb is not None:
            self._process_crumb.set_order(self.order)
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
        self._kernel = compile_plan(self, self._kernel_option)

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

    def _push_extra(self, entry, t) -> None:
        """:meth:`_push`, then the inputs behind mapping tables and fmi2SetString of the String inputs."""
        Master._push(self, entry, t)
        name = self._plan_list[entry[0]].name
        for type_, vr, slot, table, link in self._table_io.get(name, ()):
            value = self._csig[slot]
            mapped = table.get(value)
            if mapped is None:
                raise FmuStepError(
                    f"{self.system.structure.file}:{link.line}: connection {link.start} -> {link.end}: value "
                    f"{_show(type_, value)} at t={t:.9g} s is not in the mapping table "
                    f"(sources: {', '.join(_show(type_, v) for v in table)})")
            entry[2].set_values(type_, vr, [bool(mapped) if type_ == "Boolean" else int(mapped)], t)
        io = self._string_io.get(name)
        if io is not None and io[0]:
            strings = self.strings
            entry[2].set_strings(io[0], [strings[k] for k in io[1]], t)

    def _pull_extra(self, entry, t) -> None:
        """:meth:`_pull`, then fmi2GetString of the component's connected or recorded String outputs."""
        Master._pull(self, entry, t)
        io = self._string_io.get(self._plan_list[entry[0]].name)
        if io is not None and io[2]:
            strings = self.strings
            for k, value in zip(io[3], entry[2].get_strings(io[2], t), strict=True):
                strings[k] = value

    def _propagate(self) -> None:
        for entry in self._compiled:
            self._push(entry, self._t0)
            self._pull(entry, self._t0)

    def step(self, inputs=None, strings=None) -> None:
        """Advance every component from t_n to t_{n+1} (components with multiple k every k-th step).

        Parameters
        ----------
        inputs : ndarray, shape (n_inputs,), optional
            System input values at t_{n+1} (default: hold the current ones). Like the output of an upstream
            component, Jacobi gives the components the values of t_n over the step and Gauss-Seidel those of
            t_{n+1}.
        strings : sequence of str, optional
            Values of the String system inputs (:attr:`string_input_names`) at t_{n+1}, with the same timing.

        Raises
        ------
        FmuStepError
            fmi2Error/fmi2Fatal or non-finite outputs, naming component, connector and time.
        FmuDiscard
            A component discarded the step; the master stays at t_n.
        """
        if strings is not None:
            return self._step_strings(inputs, strings)
        if self._kernel is not None:  # the same calls and arithmetic, in C
            return self._kernel.step(self, inputs)
        n, h = self._n, self.step_size
        t = self._t0 + n * h
        acc, clock, push, pull = self._acc, _time.perf_counter, self._push, self._pull
        active = self._cschedule[n % self._period]
        crumb = self.crumb
        crumb[2] = t
        if self.algorithm == "jacobi":
            for entry in active:
                crumb[1] = 3 * entry[0]
                push(entry, t)
            if inputs is not None:
                self.signals[: self._n_inputs] = inputs
            for entry in active:
                crumb[1] = 3 * entry[0] + 1
                t1 = clock()
                status = entry[4](entry[3], t, entry[1] * h, 1)
                acc[entry[0]] += clock() - t1
                if status:
                    entry[2].check(status, "fmi2DoStep", t)
            t_end = t + h
            for entry in active:
                crumb[1] = 3 * entry[0] + 2
                pull(entry, t_end)
        else:
            if inputs is not None:
                self.signals[: self._n_inputs] = inputs
            for entry in active:
                i3 = 3 * entry[0]
                crumb[1] = i3
                push(entry, t)
                crumb[1] = i3 + 1
                t1 = clock()
                status = entry[4](entry[3], t, entry[1] * h, 1)
                acc[entry[0]] += clock() - t1
                if status:
                    entry[2].check(status, "fmi2DoStep", t)
                crumb[1] = i3 + 2
                pull(entry, t + h)
        if not math.isfinite(np.add.reduce(self.signals)):
            self._check_finite(t + h, f" (after the step from t={t:.9g} s)")
        self._n = n + 1

    def _step_strings(self, inputs, strings) -> None:
        # A String system input changes where a Real one does: after the components read theirs (Jacobi,
        # so they hold the value of t_n over the step) or before (Gauss-Seidel: the value of t_{n+1}).
        if self.algorithm == "jacobi":
            self.step(inputs)
            self.set_string_inputs(strings)
        else:
            self.set_string_inputs(strings)
            self.step(inputs)

    def set_string_inputs(self, values) -> None:
        """Set the String system inputs (order of :attr:`string_input_names`) at the current point.

        Call it before :meth:`initialize` for the initial values; during a run pass them to :meth:`step`.
        """
        values = list(values)
        if len(values) != len(self.string_input_names) or not all(isinstance(v, str) for v in values):
            raise DefinitionError(None, "strings", f"expected {len(self.string_input_names)} str values for "
                                  f"{', '.join(self.string_input_names) or 'no String inputs'}, got {values!r}")
        self.strings[: len(values)] = values

    def sample_strings(self) -> tuple[str, ...]:
        """Current values of the String ``record`` variables (order of :attr:`string_record_names`)."""
        strings = self.strings
        return tuple(strings[k] for k in self._str_rec_probe)

    def string_outputs(self) -> dict[str, str]:
        """Current values of the String system outputs, ``{name: value}``."""
        return {name: self.strings[k] for name, k in zip(self.string_output_names, self._str_out_probe, strict=True)}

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
        if self._kernel is not None:
            self._kernel.run(self, n_steps, None if inputs is None else np.ascontiguousarray(inputs), out, probe)
            return out
        step = self.step
        for i in range(1, n_steps + 1):
            step(None if inputs is None else inputs[i])
            gather(probe, out[i])
        return out

    def advance(self, n_steps: int, *, inputs=None, record=None, strings=None, string_record=None) -> None:
        """Run ``n_steps`` macro steps, writing the ``record`` variables after each step into ``record``.

        The same as ``step(inputs[j]); sample(record[j])`` for j = 0 .. n_steps - 1, in one call (the compiled
        kernel runs the whole stretch without returning to Python).

        Parameters
        ----------
        inputs : ndarray, shape (n_steps, n_inputs), optional
            Row j: the system inputs at t_{n+j+1} (default: hold the current ones).
        record : ndarray, shape (n_steps, n_record), float64, C order, optional
            Filled with the values of :attr:`record_names` after each step.
        strings : sequence of n_steps sequences of str, optional
            Row j: the String system inputs at t_{n+j+1} (see :meth:`step`).
        string_record : list, optional
            :meth:`sample_strings` after each step is appended to it.
        """
        if inputs is not None:
            inputs = np.ascontiguousarray(inputs, dtype=float).reshape(n_steps, self._n_inputs)
        if record is not None and (record.dtype != np.float64 or not record.flags.c_contiguous
                                   or record.shape != (n_steps, len(self.record_names))):
            raise ValueError(f"record must be a C-ordered float64 array of shape {(n_steps, len(self.record_names))}")
        crumb = self.crumb
        if strings is not None or string_record is not None:  # a system with String signals
            for j in range(n_steps):
                self.step(None if inputs is None else inputs[j], None if strings is None else strings[j])
                if record is not None:
                    self.sample(record[j])
                if string_record is not None:
                    string_record.append(self.sample_strings())
                crumb[0] = self._n
            return
        if self._kernel is not None:
            self._kernel.advance(self, n_steps, inputs, record, self._rec_probe)
            return
        for j in range(n_steps):
            self.step(None if inputs is None else inputs[j])
            if record is not None:
                self.sample(record[j])
                crumb[0] = self._n  # as the kernel does: the rows up to this step are whole

    def timing(self) -> dict[str, float]:
        """Wall time spent in fmi2DoStep per component since construction [s]."""
        return {plan.name: self._acc[i] for i, plan in enumerate(self._plan_list)}

    def reset(self) -> None:
        """fmi2Reset every FMU; call :meth:`initialize` again to start a new run (parameters re-applied)."""
        for plan in self._plan_list:
            plan.inst.reset()
        self.signals[:] = 0.0
        self.strings[:] = [""] * len(self.strings)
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
    """Number of macro steps from start to stop.

    Raises
    ------
    DefinitionError
        A time that is not a finite number, a step that is not positive, a span that is not a positive
        whole number of steps (to 1e-9), or more than :data:`MAX_STEPS` steps; the error names the field.
    """
    for field_name, value in (("start_time", start_time), ("stop_time", stop_time), ("step_size", step_size)):
        if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
            raise DefinitionError(None, field_name, f"must be a finite number of seconds, not {value!r}")
    if step_size <= 0:
        raise DefinitionError(None, "step_size", f"must be positive, not {step_size!r}")
    span = (stop_time - start_time) / step_size
    if not math.isfinite(span) or span > MAX_STEPS:
        raise DefinitionError(
            None,
            "stop_time",
            f"({stop_time} - {start_time}) / {step_size} is {span:.3g} steps; the limit is {MAX_STEPS:.0e} "
            "(a larger step or a shorter run)",
        )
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
        if (system.structure.connector(name).type or "Real") == "String":
            continue  # see _string_inputs
        column = value(time) if callable(value) else value
        column = np.asarray(column, dtype=float)
        if column.shape != time.shape:
            raise DefinitionError(
                None,
                f"inputs[{name!r}]",
                f"expected {len(time)} values (n_steps + 1), got shape {column.shape}",
            )
        type_ = system.structure.connector(name).type or "Real"
        if type_ in ("Integer", "Boolean"):
            # The signal vector is float64; an Integer/Boolean input must hold whole (0/1) values.
            if type_ == "Boolean":
                ok = np.isin(column, (0.0, 1.0))
            else:
                ok = np.isfinite(column) & (column == np.round(column))
            if not np.all(ok):
                bad = column[~ok][0]
                raise DefinitionError(None, f"inputs[{name!r}]", f"{type_} system input given {float(bad)!r}")
        u[:, system.inputs.index(name)] = column
    return u


def _string_inputs(system: System, inputs, time: np.ndarray) -> list[list[str]] | None:
    """Rows (one per communication point) of the String system inputs, or None if the system has none."""
    names = [n for n in system.inputs if system.structure.connector(n).type == "String"]
    if not names:
        return None
    columns = []
    for name in names:
        value = (inputs or {}).get(name, "")
        if callable(value):
            column = [value(float(t)) for t in time]
        else:
            column = [value] * len(time)
        bad = next((v for v in column if not isinstance(v, str)), None)
        if bad is not None:
            raise DefinitionError(None, f"inputs[{name!r}]", f"String system input given {bad!r} (a str, or "
                                  "a callable f(t) returning a str, is needed)")
        columns.append(column)
    return [list(row) for row in zip(*columns, strict=True)]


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
    handle_signals: bool = False,
    buffer=None,
    crumb=None,
) -> CoSimResult:
    """Run one co-simulation from ``start_time`` to ``stop_time``.

    Parameters
    ----------
    system : System
    stop_time, step_size, start_time : float
        [s]; (stop - start) must be a whole number of steps (at most :data:`MAX_STEPS`).
    algorithm : {"jacobi", "gauss_seidel"}
    inputs : dict, optional
        System input name -> callable ``f(t) -> array`` (t shape (n_steps + 1,)) or array of that length;
        value i is applied at communication point i. Inputs not given are 0. A String input takes a str or
        a callable ``f(t: float) -> str`` called at every communication point (not given: ``""``).
    record : sequence of str, optional
        Variables to record (default: all system outputs). String ones go to ``CoSimResult.strings`` and
        to the CSV as quoted text columns after the Real ones.
    result_file : path-like, optional
        CSV written while running: whole rows, flushed every :data:`FLUSH_SECONDS` of wall time and at the
        end, with the side-car status ``<result_file>.json`` (:func:`orchestrator.results.write_status`:
        ``complete`` false until the run reached its stop time). After an error it holds the rows up to the
        last completed communication point, and the error message says so.
    progress : bool, optional
        Show a tqdm progress bar.
    handle_signals : bool, optional
        End the run cleanly on SIGINT/SIGTERM (:class:`orchestrator.interrupts.RunInterrupted`, exit code
        130/143); for command-line use, where this process owns the signals.
    buffer : ndarray, shape (n_steps + 1, n_record), optional
        Write the rows here instead of a new array (shared memory of :mod:`orchestrator.isolation`).
    crumb : ctypes double array of 4, optional
        Breadcrumb to use instead of the master's own (see :attr:`Master.crumb`); ``crumb[0]`` is the index
        of the last row written.

    Returns
    -------
    CoSimResult
        ``stopped_early`` is set (and the rows end at the last completed point) if an FMU discarded a step.

    Raises
    ------
    RunInterrupted
        With ``handle_signals``, after SIGINT/SIGTERM (the message says where the partial results are).
    """
    from orchestrator.interrupts import RunInterrupted, interruptible
    from orchestrator.results import write_status

    n_steps = n_steps_for(start_time, stop_time, step_size)
    time = start_time + np.arange(n_steps + 1) * step_size
    u = _input_matrix(system, inputs, time)
    su = _string_inputs(system, inputs, time)
    stopped = None
    clock = _time.perf_counter
    with Master(system, step_size=step_size, algorithm=algorithm, record=record) as master:
        names, string_names = master.record_names, master.string_record_names
        srec = [] if string_names else None  # String rows, as tuples
        if (n_steps + 1) * max(len(names), 1) * 8 > MAX_RESULT_BYTES:
            raise DefinitionError(
                None,
                "record",
                f"{n_steps + 1} rows x {len(names)} variables exceed the in-memory limit of "
                f"{MAX_RESULT_BYTES / 1024**3:g} GiB: record fewer variables or run a shorter span",
            )
        rows = np.zeros((n_steps + 1, len(names))) if buffer is None else buffer
        if crumb is not None:
            master.crumb = crumb
        crumb = master.crumb
        meta = {"start_time_s": start_time, "stop_time_s": stop_time, "step_size_s": step_size,
                "system": str(system.structure.file)}
        writer = None
        if result_file is not None:
            writer = CsvWriter(result_file, names, string_names=string_names)
            write_status(result_file, complete=False, reason="running", rows=0, **meta)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n_steps, unit="step", mininterval=0.5)
        flushed = 0  # rows [0, flushed) are in the file
        ready = 0  # rows [0, ready) are complete
        wall0 = clock()
        # The FMUs' small dense mat-vecs run in this process: BLAS threads only synchronize (the environment
        # limit of orchestrator/__init__.py is too late when numpy was imported first; 17x slower on 2 cores).
        blas = single_thread_blas()
        blas.__enter__()
        with interruptible(handle_signals) as guard:

            def flush():
                nonlocal flushed
                guard.critical = True  # a signal now waits for the rows to be whole
                writer.write(time[flushed:ready], rows[flushed:ready], None if srec is None else srec[flushed:ready])
                flushed = ready
                guard.critical = False

            try:
                master.set_system_inputs(u[0])
                if su is not None:
                    master.set_string_inputs(su[0])
                master.initialize(start_time, stop_time=stop_time)
                master.sample(rows[0])
                if srec is not None:
                    srec.append(master.sample_strings())
                ready = 1
                crumb[0] = 0.0
                has_inputs = u.shape[1] > 0
                n, chunk = 0, 1
                next_flush = clock() + FLUSH_SECONDS
                while n < n_steps:
                    # Master.advance runs a chunk without returning to Python (the compiled kernel), so
                    # flushes, signals and the progress bar wait for its end: chunks grow while they take
                    # less than a twentieth of the flush period.
                    k = min(chunk, n_steps - n)
                    c0 = clock()
                    master.advance(k, inputs=u[n + 1 : n + 1 + k] if has_inputs else None,
                                   record=rows[n + 1 : n + 1 + k], string_record=srec,
                                   strings=None if su is None else su[n + 1 : n + 1 + k])
                    n += k
                    ready = n + 1
                    crumb[0] = n
                    now = clock()
                    if now - c0 < FLUSH_SECONDS / 20:
                        chunk = min(2 * chunk, MAX_CHUNK_STEPS)
                    if writer is not None and now >= next_flush:
                        flush()
                        guard.check()
                        next_flush = clock() + FLUSH_SECONDS
                    if bar is not None:
                        bar.update(k)
                if guard.signum is not None:
                    raise RunInterrupted(guard.signum)
            except FmuDiscard as exc:
                stopped = f"{exc}; stopped at t={master.time:.9g} s"
            except BaseException as exc:
                if ready:  # steps of an unfinished chunk that completed are recorded too
                    ready = master.n + 1
                if guard.signum is not None and not isinstance(exc, RunInterrupted):
                    # The signal arrived inside an FMU (pythonfmu turns the exception into fmi2Error).
                    exc = RunInterrupted(guard.signum)
                elif isinstance(exc, KeyboardInterrupt):
                    exc = RunInterrupted(2)
                if writer is not None:
                    flush()
                    writer.close()
                    last = float(time[ready - 1]) if ready else None
                    write_status(result_file, complete=False, reason=str(exc), rows=ready, last_time_s=last,
                                 **meta)
                    where = (f"results up to t={last:.9g} s are in {writer.path} (marked incomplete)" if ready
                             else f"no results were written to {writer.path}")
                    exc.args = (f"{exc}; {where}",)
                raise exc
            finally:
                blas.__exit__(None, None, None)
                if bar is not None:
                    bar.close()
        wall = clock() - wall0
        done = master.n + 1
        if writer is not None:
            ready = done
            flush()
            writer.close()
            write_status(result_file, complete=stopped is None, reason=stopped, rows=done,
                         last_time_s=float(time[done - 1]), **meta)
        timing = master.timing()
    return CoSimResult(
        time=time[:done],
        names=tuple(names),
        values=rows[:done],
        strings=MappingProxyType({name: tuple(row[j] for row in srec[:done])
                                  for j, name in enumerate(string_names)}),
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

    def __post_init__(self):
        # Absolute paths: a task may run in a process whose working directory is not the client's.
        object.__setattr__(self, "path", os.path.abspath(self.path))
        if self.parameter_set is not None and os.path.exists(self.parameter_set):
            object.__setattr__(self, "parameter_set", os.path.abspath(self.parameter_set))

    def bundles(self) -> tuple:
        """The folders a worker needs (the system's folder, a parameter set's), see :mod:`orchestrator.bundle`."""
        from orchestrator.bundle import FolderBundle

        folder = self.path if os.path.isdir(self.path) else os.path.dirname(self.path)
        folders = [folder]
        if self.parameter_set is not None and os.path.isabs(self.parameter_set):
            extra = os.path.dirname(self.parameter_set)
            if not (extra == folder or extra.startswith(folder.rstrip(os.sep) + os.sep)):
                folders.append(extra)
        return tuple(FolderBundle.from_folder(f) for f in folders)

    def _system(self) -> System:
        from orchestrator.bundle import resolve

        pset = self.parameter_set
        if pset is not None and os.path.isabs(pset):
            pset = resolve(pset)
        return load_system(resolve(self.path), parameter_set=pset, overrides=dict(self.overrides))

    @property
    def inputs(self) -> tuple[str, ...]:
        """System input connector names."""
        with self._system() as system:
            return system.inputs

    @property
    def step_size(self) -> float | None:
        """The communication step the system declares [s] (None if it declares none)."""
        with self._system() as system:
            return system.structure.step_size

    def linear_loop(self, step_size: float):
        """The analytic model of this co-simulation at ``step_size`` (``control.StateSpace``, discrete).

        Raises
        ------
        RotorcosimError
            A component has no linear model.
        """
        from orchestrator.linear_providers import loop_from_system

        with self._system() as system:
            return loop_from_system(system, step_size=step_size, algorithm=self.algorithm).state_space()

    @property
    def outputs(self) -> tuple[str, ...]:
        """System output connector names."""
        with self._system() as system:
            return system.outputs

    def __call__(self, inputs, *, step_size: float, n_steps: int, outputs) -> dict[str, np.ndarray]:
        from orchestrator.bundle import resolve

        key = (
            resolve(self.path),  # on a worker: the unpacked copy, so a changed system is a new key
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
