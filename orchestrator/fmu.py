"""FMU adapter: the only module of the orchestrator that talks FMI 2.0 (through FMPy).

:func:`read_description` extracts an FMU (after :func:`orchestrator.safety.check_zip_members`) and reads
what the master needs from ``modelDescription.xml``: variables (value reference, type, causality, unit) and
the direct-feedthrough map from ``ModelStructure/Outputs``. ``ModelStructure`` is read defensively: an
output without a ``dependencies`` attribute, or a missing ``ModelStructure``, is taken to depend on every
input (the FMI 2.0 default), never to have none.

:class:`FmuInstance` wraps one instance. Every FMI call goes through one checking path that turns
fmi2Error/fmi2Fatal into :class:`FmuStepError` naming the component, the FMI function, the simulation time
and the FMU's last log message; fmi2Discard from ``fmi2DoStep`` raises :class:`FmuDiscard` (the master's
policy is to stop at the last completed communication point). Initialization follows FMI 2.0: instantiate,
setup experiment, start values (String first, then Real/Integer/Boolean), enter initialization mode, inputs,
exit initialization mode.

For the master's hot loop the instance exposes the raw ctypes functions (``do_step``, ``get_real``, ...) and
:class:`Port`, a preallocated value-reference array with its value buffer and a numpy view on it, so a batched
``fmi2GetReal`` costs one ctypes call and no allocation.
"""

from __future__ import annotations

import collections
import ctypes
import zipfile
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from orchestrator.errors import FmuDiscard, FmuError, FmuStepError, SspError, WiringError
from orchestrator.safety import parse_xml

__all__ = ["Variable", "FmuDescription", "read_description", "start_values", "Port", "FmuInstance", "STATUS"]

#: Generation tools whose instances are parked rather than freed (see :meth:`FmuInstance.free`).
_PARK_TOOLS = ("PythonFMU",)
_PARKED: list = []
STATUS = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
_CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}


@dataclass(frozen=True)
class Variable:
    """One FMU scalar variable (FMI spellings for causality/variability/initial)."""

    name: str
    vr: int
    type: str
    causality: str
    variability: str
    initial: str | None
    unit: str | None
    start: object = None
    #: Enumeration items ``((name, value), ...)`` of its declared type; None for other types. FMI 2.0 moves an
    #: enumeration as an Integer (``type`` is "Integer"); an item name given as a parameter value is looked up here.
    items: tuple | None = None


@dataclass(frozen=True)
class FmuDescription:
    """What the master needs from one FMU's modelDescription.xml.

    ``feedthrough`` maps each output name to the frozenset of input names it depends on directly.
    """

    path: Path
    unzip_dir: Path
    guid: str
    model_identifier: str
    variables: MappingProxyType
    feedthrough: MappingProxyType
    can_handle_variable_step: bool = True
    only_one_per_process: bool = False
    generation_tool: str = ""

    def variable(self, name: str, *, component: str) -> Variable:
        """The variable ``name``; :class:`WiringError` naming ``component`` if the FMU has none."""
        try:
            return self.variables[name]
        except KeyError:
            raise WiringError(
                f"component {component!r}: FMU {self.path.name} has no variable {name!r}"
            ) from None


def _extract(path: Path) -> Path:
    """The unpacked FMU, from the content-addressed cache (:mod:`orchestrator.fmu_cache`): one copy per
    distinct archive for every run, instance and process, checked against zip-slip and zip bombs."""
    from orchestrator.fmu_cache import unpack

    return unpack(path)


def read_description(path: str | Path, *, component: str) -> FmuDescription:
    """Extract ``path`` safely and read its model description.

    Parameters
    ----------
    path : path-like
        The ``.fmu`` file.
    component : str
        Component name, used in error messages.

    Raises
    ------
    FmuError
        The file is missing, not an FMI 2.0 co-simulation FMU, or unreadable.
    """
    path = Path(path).resolve()
    if not path.is_file():
        hint = ""
        if "resources" in str(path):
            hint = " (the project's FMUs are build outputs: run 'rotorcosim build-fmus')"
        raise FmuError(f"component {component!r}: FMU file not found: {path}{hint}")
    try:
        unzip = _extract(path)
    except zipfile.BadZipFile as exc:
        raise FmuError(f"component {component!r}: {path} is not an FMU (zip) archive: {exc}") from None
    except SspError as exc:
        raise FmuError(f"component {component!r}: {exc}") from None
    xml = unzip / "modelDescription.xml"
    parse_xml(xml, error=FmuError)  # refuses entity definitions before FMPy parses the file
    try:
        md = read_model_description(str(xml), validate=False)
    except Exception as exc:  # noqa: BLE001 - FMPy raises bare exceptions for malformed descriptions
        raise FmuError(
            f"component {component!r}: cannot read {path.name}/modelDescription.xml: {exc}"
        ) from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise FmuError(
            f"component {component!r}: {path.name} is not an FMI 2.0 co-simulation FMU "
            f"(fmiVersion={md.fmiVersion}, coSimulation={'yes' if md.coSimulation else 'no'})"
        )
    variables = {}
    for v in md.modelVariables:
        variables[v.name] = Variable(
            v.name,
            int(v.valueReference),
            "Integer" if v.type == "Enumeration" else v.type,  # FMI 2.0: enumerations go as integers
            v.causality,
            v.variability,
            v.initial,
            getattr(v, "unit", None) or None,
            v.start,
            _items(v),
        )
    inputs = frozenset(n for n, v in variables.items() if v.causality == "input")
    feedthrough = {n: inputs for n, v in variables.items() if v.causality == "output"}
    for unknown in md.outputs or ():
        if unknown.variable is None or unknown.variable.name not in feedthrough:
            continue  # defensive: a broken index is ignored, the conservative default stays
        if unknown.dependencies is not None:
            feedthrough[unknown.variable.name] = frozenset(
                d.name for d in unknown.dependencies if d.causality == "input"
            )
    cs = md.coSimulation
    _check_binary(unzip, path, cs.modelIdentifier, component)
    return FmuDescription(
        path=path,
        unzip_dir=unzip,
        guid=md.guid,
        model_identifier=cs.modelIdentifier,
        variables=MappingProxyType(variables),
        feedthrough=MappingProxyType(feedthrough),
        can_handle_variable_step=bool(getattr(cs, "canHandleVariableCommunicationStepSize", True)),
        only_one_per_process=bool(getattr(cs, "canBeInstantiatedOnlyOncePerProcess", False)),
        generation_tool=md.generationTool or "",
    )


def _items(variable) -> tuple | None:
    """``((item name, value), ...)`` of an Enumeration variable's declared type (FMPy), else None."""
    if variable.type != "Enumeration" or variable.declaredType is None:
        return None
    return tuple((item.name, int(item.value)) for item in variable.declaredType.items)


def _enumeration_value(var: Variable, value, where: str) -> int:
    """The value of the enumeration item named ``value`` of ``var``; WiringError listing the items."""
    lookup = dict(var.items)
    if value not in lookup:
        raise WiringError(f"{where}: {value!r} is not an item of the variable's enumeration "
                          f"({', '.join(f'{k}={v}' for k, v in var.items)})")
    return lookup[value]


def _check_binary(unzip: Path, path: Path, model_identifier: str, component: str) -> None:
    """FmuError naming the component and the FMU's platforms if it has no binary for this one."""
    import fmpy

    if (unzip / "binaries" / fmpy.platform / f"{model_identifier}{fmpy.sharedLibraryExtension}").is_file():
        return
    binaries = unzip / "binaries"
    have = sorted(p.name for p in binaries.iterdir() if p.is_dir() and any(p.iterdir())) if binaries.is_dir() else []
    raise FmuError(
        f"component {component!r}: {path.name} has no binary for this platform ({fmpy.platform}: "
        f"binaries/{fmpy.platform}/{model_identifier}{fmpy.sharedLibraryExtension}); it has "
        + (", ".join(have) if have else "no binaries at all (source-only FMUs are not compiled here)")
    )


class Port:
    """A batch of variables of one type: ctypes value-reference array, value buffer and numpy view.

    ``values`` shares memory with the buffer passed to fmi2Get*/fmi2Set*, so the master writes and reads it
    in place.
    """

    __slots__ = ("type", "names", "n", "c_n", "vr", "buffer", "values")

    def __init__(self, type_: str, variables: list[Variable]):
        self.type = type_
        self.names = tuple(v.name for v in variables)
        self.n = len(variables)
        self.c_n = ctypes.c_size_t(self.n)
        self.vr = (ctypes.c_uint * max(self.n, 1))(*[v.vr for v in variables])
        self.buffer = (_CTYPE[type_] * max(self.n, 1))()
        self.values = np.ctypeslib.as_array(self.buffer)[: self.n]


def _coerce(value, type_: str, where: str):
    """Convert a parameter value (number, bool or CLI string) to the FMU variable's type."""
    try:
        if type_ == "Real":
            return float(value)
        if type_ == "Integer":
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(value)
            return int(value)
        if type_ == "Boolean":
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0"):
                    raise ValueError(value)
                return value.lower() in ("true", "1")
            return bool(value)
        if type_ == "String":
            return str(value)
    except (TypeError, ValueError):
        pass
    raise WiringError(f"{where}: value {value!r} cannot be converted to {type_}")


def start_values(description: FmuDescription, name: str, parameters) -> list[tuple[Variable, object]]:
    """Check parameter values against the FMU and convert them to its variable types.

    Returns
    -------
    list of (Variable, value)
        String parameters first (FMI 2.0: resource-dependent values before the others).

    Raises
    ------
    WiringError
        Unknown variable, variable that takes no start value, type or unit mismatch.
    """
    starts = []
    for var_name, pv in parameters.items():
        where = f"component {name!r}: parameter {var_name!r} ({pv.origin})"
        var = description.variables.get(var_name)
        if var is None:
            raise WiringError(f"{where}: FMU {description.path.name} has no variable {var_name!r}")
        if (
            var.variability == "constant"
            or var.causality not in ("parameter", "input")
            and var.initial not in ("exact", "approx")
        ):
            raise WiringError(
                f"{where}: variable has causality={var.causality}, "
                f"variability={var.variability}; it cannot be given a start value"
            )
        if pv.type == "Enumeration" or (pv.type is None and var.items is not None and isinstance(pv.value, str)
                                        and pv.value.strip() in dict(var.items)):
            # An item name (ssv:Enumeration, or --param comp.mode=NAME): its value from the FMU's type.
            if var.items is None:
                raise WiringError(f"{where}: an Enumeration value ({pv.value!r}) for a variable of type "
                                  f"{var.type} that declares no enumeration type")
            starts.append((var, _enumeration_value(var, str(pv.value).strip(), where)))
            continue
        if pv.type is not None and pv.type != var.type:
            raise WiringError(
                f"{where}: value type {pv.type} does not match the FMU variable type {var.type}"
            )
        if pv.unit and var.unit and pv.unit != var.unit:
            raise WiringError(f"{where}: unit {pv.unit!r} does not match the FMU variable unit {var.unit!r}")
        starts.append((var, _coerce(pv.value, var.type, where)))
    # FMI 2.0 order: String (and resource-dependent) parameters first, then the rest.
    starts.sort(key=lambda item: item[0].type != "String")
    return starts


class FmuInstance:
    """One instance of an FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    description : FmuDescription
        From :func:`read_description`.
    name : str
        Instance (component) name.
    parameters : mapping, optional
        ``{variable name: ParameterValue}`` applied as start values at every initialization.
    """

    def __init__(self, description: FmuDescription, name: str, *, parameters=None):
        self.description = description
        self.name = name
        self.parameters = dict(parameters or {})
        self.log = collections.deque(maxlen=20)
        self._slave: FMU2Slave | None = None
        self._component = None
        self.time = float("nan")
        self.fatal = False  # after fmi2Fatal only fmi2FreeInstance may be called (FMI 2.0, 2.1.3)
        self._starts = start_values(description, name, self.parameters)

    # ------------------------------------------------------------------------------------------ status
    def _fail(self, function: str, status: int, time: float, cls=FmuStepError):
        self.fatal = self.fatal or status == 4
        status_name = STATUS[status] if 0 <= status < len(STATUS) else f"status {status}"
        # pythonfmu logs its generic "Fatal py exception" after the slave's own reason: quote the reason.
        said = [m for m in self.log if not m.startswith("Fatal py exception")] or list(self.log)
        last = f": FMU says {said[-1]!r}" if said else ""
        raise cls(f"component {self.name!r}: {function} returned {status_name} at t={time:.9g} s{last}")

    def check(self, status: int, function: str, time: float) -> None:
        """Raise for ``status`` >= fmi2Discard (Discard -> :class:`FmuDiscard`)."""
        if status > 1:
            self._fail(function, status, time, FmuDiscard if status == 2 else FmuStepError)

    #: Called as ``trace(component, function, time)`` before every call outside the hot loop (set by
    #: :mod:`orchestrator.isolation` in its child process to leave a breadcrumb), or None.
    trace = None

    def _call(self, function: str, *args, time: float = float("nan"), cls=FmuError):
        if FmuInstance.trace is not None:
            FmuInstance.trace(self.name, function, time)
        try:
            return getattr(self._slave, function)(*args)
        except FMICallException as exc:
            self._fail(function, exc.status, time, cls)

    # ------------------------------------------------------------------------------------ life cycle
    def _logger(self, env, instance, status, category, message):
        self.log.append((message or b"").decode("utf-8", "replace"))

    def instantiate(self) -> None:
        """fmi2Instantiate (loads the shared library for this instance)."""
        d = self.description
        if FmuInstance.trace is not None:
            FmuInstance.trace(self.name, "instantiate", float("nan"))
        self._slave = FMU2Slave(
            guid=d.guid,
            unzipDirectory=str(d.unzip_dir),
            modelIdentifier=d.model_identifier,
            instanceName=self.name,
        )
        # Per-instance callbacks so that error messages quote this instance's own log.
        from fmpy import calloc, free

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            # loggingOn: pythonfmu forwards a slave's log messages (its error texts) only with logging on.
            self._slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:  # noqa: BLE001 - FMPy raises a bare Exception when instantiation fails
            self._slave = None
            last = f": FMU says {self.log[-1]!r}" if self.log else ""  # the FMU's own reason (native FMUs log it)
            raise FmuError(
                f"component {self.name!r}: fmi2Instantiate failed for {d.path.name}: {exc}{last}"
            ) from None
        self._component = self._slave.component
        dll = self._slave.dll
        # Private function objects (dll[name] is not cached, unlike dll.name that FMPy configures): the
        # get/set ones have no argtypes and are called with ready ctypes arguments, which saves ~0.5 us
        # of argument conversion per call in the hot loop.
        self.handle = ctypes.c_void_p(self._component)
        self.do_step = dll["fmi2DoStep"]
        self.do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        self.do_step.restype = ctypes.c_int
        self.get, self.set = {}, {}
        for type_ in ("Real", "Integer", "Boolean"):
            for table, verb in ((self.get, "Get"), (self.set, "Set")):
                fn = dll[f"fmi2{verb}{type_}"]
                fn.argtypes, fn.restype = None, ctypes.c_int
                table[type_] = fn

    @property
    def component(self):
        """The fmi2Component handle as an int (see :attr:`handle` for the ctypes object)."""
        return self._component

    def _apply_start_values(self, time: float) -> None:
        for var, value in self._starts:
            if var.type == "Real":
                self._call("setReal", [var.vr], [value], time=time)
            elif var.type == "Integer":
                self._call("setInteger", [var.vr], [value], time=time)
            elif var.type == "Boolean":
                self._call("setBoolean", [var.vr], [value], time=time)
            else:
                self._call("setString", [var.vr], [value], time=time)

    def setup(self, start_time: float, *, stop_time: float | None = None) -> None:
        """fmi2SetupExperiment, start values, fmi2EnterInitializationMode (instantiating if needed)."""
        if self._slave is None:
            self.instantiate()
        self._call("setupExperiment", None, start_time, stop_time, time=start_time)
        self._apply_start_values(start_time)
        self._call("enterInitializationMode", time=start_time)
        self.time = start_time

    def exit_initialization(self) -> None:
        """fmi2ExitInitializationMode (call after the inputs are set)."""
        self._call("exitInitializationMode", time=self.time)

    def read(self, port: Port) -> None:
        """Batched fmi2Get* into ``port.values``."""
        if port.n:
            self.check(
                self.get[port.type](self.handle, port.vr, port.c_n, port.buffer),
                f"fmi2Get{port.type}",
                self.time,
            )

    def write(self, port: Port) -> None:
        """Batched fmi2Set* from ``port.values``."""
        if port.n:
            self.check(
                self.set[port.type](self.handle, port.vr, port.c_n, port.buffer),
                f"fmi2Set{port.type}",
                self.time,
            )

    def get_strings(self, vrs, time: float) -> list[str]:
        """fmi2GetString of the value references ``vrs`` (decoded as UTF-8) at ``time`` [s], checked."""
        values = self._call("getString", vrs, time=time, cls=FmuStepError)
        return ["" if v is None else v.decode("utf-8", "replace") for v in values]

    def set_strings(self, vrs, values, time: float) -> None:
        """fmi2SetString of ``values`` (str, encoded as UTF-8) to the value references ``vrs``, checked."""
        self.set_values("String", vrs, values, time)

    def set_values(self, type_: str, vrs, values, time: float) -> None:
        """fmi2Set<type_> of ``values`` (Python numbers, bools or str) through FMPy, checked (outside the
        batched ports)."""
        self._call(f"set{type_}", vrs, values, time=time, cls=FmuStepError)

    def step(self, time: float, step_size: float) -> None:
        """fmi2DoStep from ``time`` over ``step_size`` [s] (checked)."""
        self.check(self.do_step(self.handle, time, step_size, 1), "fmi2DoStep", time)
        self.time = time + step_size

    def reset(self) -> None:
        """fmi2Reset; the next :meth:`setup` re-applies the parameters.

        After fmi2Fatal the instance cannot be reset: it is freed, and :meth:`setup` instantiates anew.
        """
        if self._slave is not None:
            if self.fatal:
                self.free()
                return
            self._call("reset", time=self.time)

    def terminate(self) -> None:
        """fmi2Terminate (skipped after fmi2Fatal; errors are reported, the instance can still be freed)."""
        if self._slave is not None and not self.fatal:
            self._call("terminate", time=self.time)

    def free(self) -> None:
        """fmi2FreeInstance; :meth:`instantiate` may be called again.

        The shared library stays loaded (no dlclose). Instances of FMUs generated by PythonFMU are parked
        instead of freed: they run in this interpreter, and freeing them (pythonfmu 0.7) corrupted the
        interpreter's heap, which crashed the process later in the garbage collector. A parked instance
        costs its Python object until the process exits; reuse instances with :meth:`reset` in loops.
        """
        if self._slave is not None:
            slave, self._slave, self._component = self._slave, None, None
            self.fatal = False
            if self.description.generation_tool.startswith(_PARK_TOOLS):
                _PARKED.append((slave, self._callbacks))
            else:
                slave.fmi2FreeInstance(slave.component)
