"""Reading SSP 1.0 system structures (``.ssp`` archive, directory or ``SystemStructure.ssd``).

The supported subset is one flat system of FMU components:

* ``ssd:Component`` of type ``application/x-fmu-sharedlibrary`` (co-simulation), with its connectors
  (kind, type ``ssc:Real|Integer|Boolean|String``, unit);
* ``ssd:Connection`` between component connectors and/or the system's own connectors, optionally with an
  ``ssc:LinearTransformation`` (``end = factor * start + offset``);
* ``ssc:Units`` (base-unit exponents, factor, offset) used for unit checks and conversions;
* ``ssd:ParameterBindings`` on the system and on components, inline ``ssv:ParameterSet`` or ``.ssv`` files;
* ``ssd:DefaultExperiment`` (``startTime``, ``stopTime``) with the project annotation
  ``<ssc:Annotation type="org.rotorcosim.step"><rc:Step size="1e-3"/></ssc:Annotation>`` for the macro
  step [s]; the same annotation type on a component, ``<rc:Step multiple="5"/>``, makes it step every 5th
  macro step.

Anything else that changes the meaning of the system (nested systems, signal dictionaries, parameter
mappings, mapping transformations, model-exchange components) is refused with an :class:`SspError` naming
the file and line, never silently ignored. Documents are validated against the SSP 1.0 XSD schemas shipped
with FMPy and parsed with entity expansion off (:mod:`orchestrator.safety`).

Parameter precedence (last wins): component-level bindings, then system-level bindings (in document order),
then the chosen parameter set (``parameter_set=``), then single ``overrides``. Parameter names at system
level are ``"component.variable"``; at component level the FMU variable name (after the binding's prefix).
"""

from __future__ import annotations

import functools
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any
from urllib.parse import unquote, urlparse

from lxml import etree

from orchestrator.errors import SspError
from orchestrator.safety import parse_xml, safe_extract

__all__ = [
    "NS",
    "STEP_ANNOTATION",
    "Connector",
    "Component",
    "Connection",
    "UnitDefinition",
    "ParameterValue",
    "SystemStructure",
    "read_ssp",
    "read_ssv",
    "find_parameter_set",
    "parse_overrides",
]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
}
#: Annotation type carrying the macro step size (DefaultExperiment) and step multiples (Component).
STEP_ANNOTATION = "org.rotorcosim.step"
FMU_TYPE = "application/x-fmu-sharedlibrary"
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
CONNECTOR_TYPES = ("Real", "Integer", "Boolean", "String")


@dataclass(frozen=True)
class Connector:
    """A connector of a component or of the system.

    ``kind`` is the SSP kind (input, output, parameter, calculatedParameter, inout); ``type`` one of
    ``Real, Integer, Boolean, String`` or None when the SSD leaves it to the FMU; ``unit`` the SSD unit name.
    """

    name: str
    kind: str
    type: str | None = None
    unit: str | None = None
    line: int | None = None


@dataclass(frozen=True)
class Component:
    """An FMU component: ``source`` is the resolved FMU path; it steps every ``step_multiple`` macro steps."""

    name: str
    source: Path
    connectors: tuple[Connector, ...] = ()
    step_multiple: int = 1
    line: int | None = None

    def connector(self, name: str) -> Connector | None:
        """The connector called ``name`` or None."""
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class Connection:
    """A causal connection ``end = factor * start + offset``; ``None`` element means the system itself."""

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    factor: float = 1.0
    offset: float = 0.0
    suppress_unit_conversion: bool = False
    line: int | None = None

    @property
    def start(self) -> str:
        """Dotted name of the source, ``component.connector`` or the system connector name."""
        return _dotted(self.start_element, self.start_connector)

    @property
    def end(self) -> str:
        """Dotted name of the destination."""
        return _dotted(self.end_element, self.end_connector)


def _dotted(element: str | None, connector: str) -> str:
    return connector if element is None else f"{element}.{connector}"


@dataclass(frozen=True)
class UnitDefinition:
    """An SSP unit: ``value_SI_base = factor * value + offset`` with base-unit ``exponents``
    (kg, m, s, A, K, mol, cd, rad)."""

    name: str
    exponents: tuple[int, ...] = (0,) * 8
    factor: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class ParameterValue:
    """One parameter value. ``type`` None means "take the type of the FMU variable" (CLI overrides)."""

    name: str
    value: Any
    type: str | None = None
    unit: str | None = None
    origin: str = ""


@dataclass(frozen=True)
class SystemStructure:
    """A parsed, validated SSP system (one flat level of FMU components).

    ``parameters`` maps component name -> {variable name -> ParameterValue}, precedence already applied.
    ``workdir`` is the temporary extraction directory of a ``.ssp`` archive (removed by :meth:`cleanup`).
    """

    file: Path
    name: str
    components: tuple[Component, ...]
    connectors: tuple[Connector, ...]
    connections: tuple[Connection, ...]
    units: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    parameters: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None
    algorithm: str | None = None  # coupling scheme the system declares (annotation), None = Jacobi
    parameter_set: str | None = None
    workdir: Path | None = None

    def component(self, name: str) -> Component:
        """The component called ``name``; :class:`SspError` if there is none."""
        for c in self.components:
            if c.name == name:
                return c
        raise SspError(
            f"{self.file}: no component {name!r} (components: {', '.join(c.name for c in self.components)})"
        )

    def connector(self, name: str) -> Connector | None:
        """The system-level connector ``name`` or None."""
        return next((c for c in self.connectors if c.name == name), None)

    def cleanup(self) -> None:
        """Remove the temporary extraction directory, if any."""
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)


# ----------------------------------------------------------------------------------------------- schema
@functools.cache
def _schema(name: str) -> etree.XMLSchema:
    import fmpy.ssp

    path = Path(fmpy.ssp.__file__).parent / "schema" / name
    return etree.XMLSchema(etree.parse(str(path)))


def _validate(tree: etree._ElementTree, path: Path, schema_file: str) -> None:
    schema = _schema(schema_file)
    if not schema.validate(tree):
        errors = [f"{path}:{e.line}: {e.message}" for e in schema.error_log][:5]
        raise SspError("schema validation failed (SSP 1.0 XSD): " + "; ".join(errors))


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _where(path: Path, el) -> str:
    return f"{path}:{el.sourceline}"


def _float(path: Path, el, attr: str, default=None) -> float | None:
    raw = el.get(attr)
    if raw is None:
        return default
    try:
        return float(raw)
    except ValueError:
        raise SspError(f"{_where(path, el)}: attribute {attr}={raw!r} is not a number") from None


# -------------------------------------------------------------------------------------------- locating
def _locate(path: Path) -> tuple[Path, Path | None]:
    """Return (ssd file, temporary workdir or None) for an archive, directory or ssd path."""
    if not path.exists():
        raise SspError(f"{path}: no such file or directory")
    if path.is_dir():
        ssd = path / "SystemStructure.ssd"
        if not ssd.is_file():
            raise SspError(f"{path}: directory holds no SystemStructure.ssd")
        return ssd, None
    if path.suffix.lower() == ".ssp":
        workdir = Path(tempfile.mkdtemp(prefix="rotorcosim-ssp-"))
        try:
            safe_extract(path, workdir)
        except BaseException:
            shutil.rmtree(workdir, ignore_errors=True)
            raise
        ssd = workdir / "SystemStructure.ssd"
        if not ssd.is_file():
            shutil.rmtree(workdir, ignore_errors=True)
            raise SspError(f"{path}: archive holds no SystemStructure.ssd at its root")
        return ssd, workdir
    return path, None


def _resolve_uri(base: Path, uri: str, where: str) -> Path:
    parsed = urlparse(uri)
    if parsed.scheme == "file":
        return Path(unquote(parsed.path))
    if parsed.scheme and len(parsed.scheme) > 1:
        raise SspError(f"{where}: unsupported URI scheme in {uri!r} (only relative paths and file: URIs)")
    return (base / unquote(uri)).resolve()


# ------------------------------------------------------------------------------------------ annotations
def _step_annotation(path: Path, annotations, attr: str, *, optional: bool = False) -> str | None:
    if annotations is None:
        return None
    for ann in annotations.iterfind(_q("ssc", "Annotation")):
        if ann.get("type") != STEP_ANNOTATION:
            continue
        for child in ann:
            if isinstance(child.tag, str) and child.get(attr) is not None:
                return child.get(attr)
        if optional:
            return None
        raise SspError(
            f"{_where(path, ann)}: annotation {STEP_ANNOTATION!r} needs a child element with "
            f"attribute {attr!r}"
        )
    return None


# ---------------------------------------------------------------------------------------------- pieces
def _connectors(path: Path, element) -> tuple[Connector, ...]:
    block = element.find(_q("ssd", "Connectors"))
    if block is None:
        return ()
    out = []
    for c in block.iterfind(_q("ssd", "Connector")):
        ctype, unit = None, None
        for child in c:
            if not isinstance(child.tag, str) or not child.tag.startswith(f"{{{NS['ssc']}}}"):
                continue
            local = etree.QName(child).localname
            if local in CONNECTOR_TYPES:
                ctype, unit = local, child.get("unit")
            elif local in ("Enumeration", "Binary"):
                raise SspError(
                    f"{_where(path, child)}: connector {c.get('name')!r}: type ssc:{local} is not supported"
                )
        out.append(Connector(c.get("name"), c.get("kind"), ctype, unit, c.sourceline))
    names = [c.name for c in out]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise SspError(f"{_where(path, block)}: duplicate connector name(s) {sorted(dup)}")
    return tuple(out)


def _units(path: Path, root) -> dict[str, UnitDefinition]:
    units = {}
    block = root.find(_q("ssd", "Units"))
    if block is None:
        return units
    for u in block.iterfind(_q("ssc", "Unit")):
        base = u.find(_q("ssc", "BaseUnit"))
        if base is None:
            exps, factor, offset = (0,) * 8, 1.0, 0.0
        else:
            exps = tuple(int(base.get(b, "0")) for b in BASE_UNITS)
            factor = _float(path, base, "factor", 1.0)
            offset = _float(path, base, "offset", 0.0)
        units[u.get("name")] = UnitDefinition(u.get("name"), exps, factor, offset)
    return units


def _connection(path: Path, el) -> Connection:
    factor, offset = 1.0, 0.0
    for child in el:
        if not isinstance(child.tag, str):
            continue
        local = etree.QName(child).localname
        if local == "LinearTransformation":
            factor = _float(path, child, "factor", 1.0)
            offset = _float(path, child, "offset", 0.0)
        elif local.endswith("Transformation"):
            start = _dotted(el.get("startElement"), el.get("startConnector"))
            end = _dotted(el.get("endElement"), el.get("endConnector"))
            raise SspError(
                f"{_where(path, child)}: connection {start} -> {end}: ssc:{local} is not "
                "supported (only ssc:LinearTransformation)"
            )
    return Connection(
        el.get("startElement"),
        el.get("startConnector"),
        el.get("endElement"),
        el.get("endConnector"),
        factor,
        offset,
        el.get("suppressUnitConversion", "false") == "true",
        el.sourceline,
    )


def _refuse_unsupported(path: Path, system) -> None:
    elements = system.find(_q("ssd", "Elements"))
    if elements is not None:
        for el in elements:
            if not isinstance(el.tag, str):
                continue
            local = etree.QName(el).localname
            if local == "System":
                raise SspError(
                    f"{_where(path, el)}: nested ssd:System {el.get('name')!r} is not supported "
                    "(flatten the system into one level of components)"
                )
            if local == "SignalDictionaryReference":
                raise SspError(f"{_where(path, el)}: ssd:SignalDictionaryReference is not supported")
    sd = system.find(_q("ssd", "SignalDictionaries"))
    if sd is not None:
        raise SspError(f"{_where(path, sd)}: ssd:SignalDictionaries are not supported")


# ----------------------------------------------------------------------------------------- parameters
def read_ssv(path: str | Path) -> tuple[str, list[ParameterValue]]:
    """Read a ``.ssv`` parameter set file.

    Returns
    -------
    name : str
        The ParameterSet's name.
    values : list of ParameterValue
        In document order.
    """
    path = Path(path)
    tree = parse_xml(path)
    _validate(tree, path, "SystemStructureParameterValues.xsd")
    return _parameter_set(path, tree.getroot())


def _parameter_set(path: Path, pset) -> tuple[str, list[ParameterValue]]:
    values = []
    for p in pset.iterfind(f"{_q('ssv', 'Parameters')}/{_q('ssv', 'Parameter')}"):
        typed = next((c for c in p if isinstance(c.tag, str) and c.tag.startswith(f"{{{NS['ssv']}}}")), None)
        local = etree.QName(typed).localname if typed is not None else None
        where = _where(path, p)
        if local == "Real":
            value = _float(path, typed, "value")
        elif local == "Integer":
            value = int(typed.get("value"))
        elif local == "Boolean":
            value = typed.get("value") in ("true", "1")
        elif local == "String":
            value = typed.get("value")
        else:
            raise SspError(f"{where}: parameter {p.get('name')!r}: value type ssv:{local} is not supported")
        values.append(ParameterValue(p.get("name"), value, local, typed.get("unit"), where))
    return pset.get("name"), values


def _bindings(path: Path, element) -> list[tuple[str, list[ParameterValue]]]:
    """(set name, values with the binding prefix stripped) for each ParameterBinding of ``element``."""
    out = []
    block = element.find(_q("ssd", "ParameterBindings"))
    if block is None:
        return out
    for b in block.iterfind(_q("ssd", "ParameterBinding")):
        where = _where(path, b)
        if b.find(_q("ssd", "ParameterMapping")) is not None:
            raise SspError(f"{where}: ssd:ParameterMapping is not supported")
        if b.get("type", "application/x-ssp-parameter-set") != "application/x-ssp-parameter-set":
            raise SspError(f"{where}: parameter binding type {b.get('type')!r} is not supported")
        if b.get("sourceBase", "SSD") != "SSD":
            raise SspError(f"{where}: sourceBase={b.get('sourceBase')!r} is not supported (only 'SSD')")
        if b.get("source"):
            name, values = read_ssv(_resolve_uri(path.parent, b.get("source"), where))
        else:
            inline = b.find(f"{_q('ssd', 'ParameterValues')}/{_q('ssv', 'ParameterSet')}")
            if inline is None:
                raise SspError(
                    f"{where}: parameter binding has neither a source nor an inline ssv:ParameterSet"
                )
            _validate(etree.ElementTree(_detached(inline)), path, "SystemStructureParameterValues.xsd")
            name, values = _parameter_set(path, inline)
        prefix = b.get("prefix", "")
        stripped = [
            ParameterValue(v.name[len(prefix) :], v.value, v.type, v.unit, v.origin)
            for v in values
            if v.name.startswith(prefix)
        ]
        out.append((name, stripped))
    return out


def _detached(el):
    """Deep copy of ``el`` as a document root (for validating an inline parameter set)."""
    from copy import deepcopy

    return deepcopy(el)


def _split_dotted(name: str, components: dict, where: str) -> tuple[str, str]:
    # Variable names may contain dots (structured naming), component names are matched longest-first.
    for comp in sorted(components, key=len, reverse=True):
        if name.startswith(comp + "."):
            return comp, name[len(comp) + 1 :]
    raise SspError(
        f"{where}: parameter {name!r} names no component (expected 'component.variable'; "
        f"components: {', '.join(components)})"
    )


def find_parameter_set(base: Path, name: str) -> Path:
    """Find the ``.ssv`` file for the parameter set ``name`` (a path, or a ParameterSet name or file stem
    among the ``.ssv`` files next to the SSD and in its ``resources/`` folder)."""
    candidate = Path(name)
    if candidate.suffix == ".ssv" and (candidate.is_file() or (base / candidate).is_file()):
        return candidate if candidate.is_file() else base / candidate
    files = sorted(list(base.glob("*.ssv")) + list((base / "resources").glob("*.ssv")))
    for f in files:
        if f.stem == name:
            return f
    for f in files:
        if read_ssv(f)[0] == name:
            return f
    raise SspError(
        f"{base}: no parameter set {name!r} (available: "
        f"{', '.join(sorted(read_ssv(f)[0] or f.stem for f in files)) or 'none'})"
    )


def parse_overrides(items) -> dict[str, str]:
    """Turn ``["comp.var=value", ...]`` (CLI ``--param``) into ``{"comp.var": "value"}``."""
    out = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise SspError(f"--param {item!r}: expected component.variable=value")
        out[name.strip()] = value.strip()
    return out


# ----------------------------------------------------------------------------------------------- main
def read_ssp(
    path: str | Path, *, parameter_set: str | None = None, overrides: dict[str, Any] | None = None
) -> SystemStructure:
    """Read and validate an SSP system.

    Parameters
    ----------
    path : path-like
        A ``.ssp`` archive, a directory holding ``SystemStructure.ssd``, or the ``.ssd`` file.
    parameter_set : str, optional
        A ``.ssv`` path, file stem or ParameterSet name applied on top of the SSD's bindings.
    overrides : dict, optional
        ``{"component.variable": value}`` applied last (value as number, bool or string).

    Returns
    -------
    SystemStructure
    """
    ssd, workdir = _locate(Path(path))
    try:
        return _read(ssd, workdir, parameter_set, overrides)
    except BaseException:
        if workdir is not None:
            shutil.rmtree(workdir, ignore_errors=True)
        raise


def _read(ssd: Path, workdir, parameter_set, overrides) -> SystemStructure:
    tree = parse_xml(ssd)
    root = tree.getroot()
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise SspError(
            f"{ssd}:{root.sourceline}: root element {root.tag!r} is not an SSP 1.0 "
            "ssd:SystemStructureDescription"
        )
    _validate(tree, ssd, "SystemStructureDescription.xsd")
    system = root.find(_q("ssd", "System"))
    _refuse_unsupported(ssd, system)

    components = []
    elements = system.find(_q("ssd", "Elements"))
    for el in elements.iterfind(_q("ssd", "Component")) if elements is not None else ():
        where = _where(ssd, el)
        if el.get("type", FMU_TYPE) != FMU_TYPE:
            raise SspError(
                f"{where}: component {el.get('name')!r}: type {el.get('type')!r} is not supported "
                f"(only {FMU_TYPE})"
            )
        if el.get("implementation", "any") == "ModelExchange":
            raise SspError(f"{where}: component {el.get('name')!r}: ModelExchange is not supported")
        multiple = _step_annotation(ssd, el.find(_q("ssd", "Annotations")), "multiple")
        try:
            k = 1 if multiple is None else int(multiple)
        except ValueError:
            k = 0
        if k < 1:
            raise SspError(
                f"{where}: component {el.get('name')!r}: step multiple {multiple!r} is not a positive integer"
            )
        source = _resolve_uri(ssd.parent, el.get("source"), where)
        components.append(Component(el.get("name"), source, _connectors(ssd, el), k, el.sourceline))
    names = [c.name for c in components]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise SspError(f"{ssd}: duplicate component name(s) {sorted(dup)}")
    by_name = {c.name: c for c in components}

    connections_el = system.find(_q("ssd", "Connections"))
    connections = tuple(
        _connection(ssd, c)
        for c in (connections_el.iterfind(_q("ssd", "Connection")) if connections_el is not None else ())
    )

    params: dict[str, dict[str, ParameterValue]] = {c.name: {} for c in components}
    # Component-level bindings first, then system-level ones override them (higher level wins).
    if elements is not None:
        for el in elements.iterfind(_q("ssd", "Component")):
            for _, values in _bindings(ssd, el):
                for v in values:
                    params[el.get("name")][v.name] = v

    def apply_system_level(values):
        for v in values:
            comp, var = _split_dotted(v.name, by_name, v.origin)
            params[comp][var] = ParameterValue(var, v.value, v.type, v.unit, v.origin)

    for _, values in _bindings(ssd, system):
        apply_system_level(values)
    set_name = None
    if parameter_set is not None:
        ssv = find_parameter_set(ssd.parent, parameter_set)
        set_name, values = read_ssv(ssv)
        set_name = set_name or ssv.stem
        apply_system_level(values)
    for name, value in (overrides or {}).items():
        apply_system_level([ParameterValue(name, value, None, None, f"override {name}={value}")])

    de = root.find(_q("ssd", "DefaultExperiment"))
    start = stop = step = algorithm = None
    if de is not None:
        start, stop = _float(ssd, de, "startTime"), _float(ssd, de, "stopTime")
        algorithm = _step_annotation(ssd, de.find(_q("ssd", "Annotations")), "algorithm", optional=True)
        if algorithm is not None:
            algorithm = algorithm.replace("-", "_")
            if algorithm not in ("jacobi", "gauss_seidel"):
                raise SspError(f"{ssd}:{de.sourceline}: algorithm {algorithm!r} is not jacobi or gauss-seidel")
        raw = _step_annotation(ssd, de.find(_q("ssd", "Annotations")), "size")
        if raw is not None:
            try:
                step = float(raw)
            except ValueError:
                step = -1.0
            if not step > 0:
                raise SspError(f"{ssd}:{de.sourceline}: step size {raw!r} is not a positive number")

    return SystemStructure(
        file=ssd,
        name=system.get("name"),
        components=tuple(components),
        connectors=_connectors(ssd, system),
        connections=connections,
        units=MappingProxyType(_units(ssd, root)),
        parameters=MappingProxyType({k: MappingProxyType(v) for k, v in params.items()}),
        start_time=start,
        stop_time=stop,
        step_size=step,
        algorithm=algorithm,
        parameter_set=set_name,
        workdir=workdir,
    )
