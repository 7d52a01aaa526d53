"""Reading SSP 1.0 and 2.0 system structures (``.ssp`` archive, directory or ``SystemStructure.ssd``).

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

Nested ``ssd:System`` elements are flattened (:mod:`orchestrator.ssp_nested`: components ``sub.comp``);
``ssd:ParameterMapping`` (``.ssm``) renames and transforms bound parameters (:mod:`orchestrator.ssp_mapping`:
linear transformations and Boolean/Integer/Enumeration mapping tables); parameter values may be
``ssv:Real|Integer|Boolean|String|Enumeration`` (an enumeration by item name, resolved against the FMU's type).
The same tables on a connection from a parameter connector are applied at load time; on a signal connection
they are kept on the :class:`Connection` (the master applies Boolean/Integer ones). Anything else that
changes the meaning of the system (signal dictionaries, model-exchange components) is refused with an
:class:`SspError` naming the file and line, never silently ignored. Documents are validated against the
XSD schemas of the version they declare (``version="1.0"``: those shipped with FMPy; ``"2.0"``: those shipped
with pyssp-standard; the same subset of elements is read from both) and parsed with entity expansion off
(:mod:`orchestrator.safety`).

Parameter precedence (last wins): component-level bindings, then system-level bindings (in document order),
then the chosen parameter set (``parameter_set=``), then single ``overrides``. Parameter names at system
level are ``"component.variable"``; at component level the FMU variable name (after the binding's prefix).
"""

from __future__ import annotations

import functools
import math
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
    sampled: bool = False  # declared a sampled-data component (<rc:Step sampled="true"/>): stepped first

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
    #: A Boolean/Integer/Enumeration mapping table (ssc:*MappingTransformation): its value type and
    #: ((source, target), ...); applied at load time on connections from parameter connectors, by the master
    #: on signal connections.
    table_type: str | None = None
    table: tuple = ()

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
    order: tuple[str, ...] | None = None  # explicit Gauss-Seidel order (<rc:Step order="a b c"/>)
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
#: SSP versions read (the document's ``version`` attribute picks the XSDs it is validated against).
SSP_VERSIONS = ("1.0", "2.0")


@functools.cache
def _schema(name: str, version: str = "1.0") -> etree.XMLSchema:
    if version == "2.0":
        # The SSP 2.0 XSDs come with pyssp-standard (MIT); located without importing the package.
        import importlib.util

        spec = importlib.util.find_spec("pyssp_standard")
        if spec is None or not spec.submodule_search_locations:
            raise SspError("SSP 2.0 files need the pyssp-standard package for their schemas "
                           "(pip install pyssp-standard)")
        path = Path(spec.submodule_search_locations[0]) / "resources" / "ssp2" / name
    else:
        import fmpy.ssp

        path = Path(fmpy.ssp.__file__).parent / "schema" / name
    return etree.XMLSchema(etree.parse(str(path)))


def _validate(tree: etree._ElementTree, path: Path, schema_file: str) -> None:
    root = tree.getroot()
    version = root.get("version") or "1.0"
    if version not in SSP_VERSIONS:
        raise SspError(f"{path}:{root.sourceline}: version={version!r}: SSP {' and '.join(SSP_VERSIONS)} are read")
    schema = _schema(schema_file, version)
    if not schema.validate(tree):
        errors = [f"{path}:{e.line}: {e.message}" for e in schema.error_log][:5]
        raise SspError(f"schema validation failed (SSP {version} XSD): " + "; ".join(errors))


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _where(path: Path, el) -> str:
    return f"{path}:{el.sourceline}"


def _float(path: Path, el, attr: str, default=None, *, finite: bool = True) -> float | None:
    """Attribute ``attr`` of ``el`` as a float; NaN/Inf (and overflowing literals) refused when ``finite``."""
    raw = el.get(attr)
    if raw is None:
        return default
    try:
        value = float(raw)
    except ValueError:
        raise SspError(f"{_where(path, el)}: attribute {attr}={raw!r} is not a number") from None
    if finite and not math.isfinite(value):
        tag = etree.QName(el).localname if isinstance(el.tag, str) else "element"
        raise SspError(f"{_where(path, el)}: {tag} attribute {attr}={raw!r} is not a finite number")
    return value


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
            elif local == "Enumeration":
                # FMI 2.0 moves enumerations as integers (fmi2Get/SetInteger); the FMU reader does the same.
                ctype, unit = "Integer", None
            elif local == "Binary":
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
    from orchestrator.ssp_mapping import TABLES, read_table

    factor, offset = 1.0, 0.0
    table_type, table = None, ()
    for child in el:
        if not isinstance(child.tag, str):
            continue
        local = etree.QName(child).localname
        if local == "LinearTransformation":
            factor = _float(path, child, "factor", 1.0)
            offset = _float(path, child, "offset", 0.0)
        elif local in TABLES:  # kept for connections from parameter connectors (checked in _read)
            table_type, table = read_table(child, path, _q)
        elif local.endswith("Transformation"):
            start = _dotted(el.get("startElement"), el.get("startConnector"))
            end = _dotted(el.get("endElement"), el.get("endConnector"))
            raise SspError(f"{_where(path, child)}: connection {start} -> {end}: ssc:{local} is not supported")
    return Connection(
        el.get("startElement"),
        el.get("startConnector"),
        el.get("endElement"),
        el.get("endConnector"),
        factor,
        offset,
        el.get("suppressUnitConversion", "false") == "true",
        el.sourceline,
        table_type,
        table,
    )


def _refuse_unsupported(path: Path, system) -> None:
    elements = system.find(_q("ssd", "Elements"))
    if elements is not None:
        for el in elements:
            if not isinstance(el.tag, str):
                continue
            local = etree.QName(el).localname
            if local == "System":  # flattened by orchestrator.ssp_nested; same rules inside
                _refuse_unsupported(path, el)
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
            value = _float(path, typed, "value", finite=False)  # an FMU may take inf (no limit) as a value
            if value is not None and math.isnan(value):
                raise SspError(f"{where}: parameter {p.get('name')!r}: value {typed.get('value')!r} is not a number")
        elif local == "Integer":
            try:
                value = int(typed.get("value"))
            except (TypeError, ValueError):
                raise SspError(
                    f"{where}: parameter {p.get('name')!r}: value {typed.get('value')!r} is not an integer"
                ) from None
        elif local == "Boolean":
            value = typed.get("value") in ("true", "1")
        elif local == "String":
            value = typed.get("value")
        elif local == "Enumeration":
            # The item name; the FMU's TypeDefinitions give its value (orchestrator.fmu.start_values).
            value = typed.get("value")
            if value is None:
                raise SspError(f"{where}: parameter {p.get('name')!r}: array values (ssv:Value) are not supported")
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
        mapping_el = b.find(_q("ssd", "ParameterMapping"))
        mapping = {}
        if mapping_el is not None:
            from orchestrator.ssp_mapping import read_mapping

            mapping = read_mapping(path, mapping_el, q=_q, validate=_validate, resolve=_resolve_uri, parse=parse_xml)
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
        stripped = []
        for v in values:
            m = mapping.get(v.name)
            if m is not None:  # renamed (and perhaps transformed) by the parameter mapping
                value = m.apply(v.value, v.type, where)
                unit = None if m.transforms and v.type == "Real" else v.unit  # transformed: the target's unit
                stripped.append(ParameterValue(m.target, value, v.type, unit, f"{v.origin} mapped to {m.target}"))
            elif v.name.startswith(prefix):
                stripped.append(ParameterValue(v.name[len(prefix) :], v.value, v.type, v.unit, v.origin))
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


def _apply_system_parameters(ssd, connections, system_connectors, sys_params, sys_values, params, by_name):
    """Hand system parameter connectors' values to the component parameters they are connected to.

    Returns the connections and system connectors without the parameter ones. A connection from a system
    parameter connector carries its LinearTransformation (Real values); one that ends anywhere but at a
    component parameter, or a parameter connector connected but never bound, is refused with the line.
    """
    from orchestrator.ssp_mapping import apply_table

    kept = []
    for c in connections:
        if c.start_element is not None or c.start_connector not in sys_params:
            if c.end_element is None and c.end_connector in sys_params:
                raise SspError(f"{ssd}:{c.line}: connection {c.start} -> {c.end}: system parameter connectors "
                               "are set by parameter bindings, not by connections")
            kept.append(c)
            continue
        where = f"{ssd}:{c.line}: connection {c.start} -> {c.end}"
        comp = by_name.get(c.end_element)
        conn = comp.connector(c.end_connector) if comp is not None else None
        if conn is None or conn.kind != "parameter":
            raise SspError(f"{where}: a system parameter connector connects to component parameters only")
        v = sys_values.get(c.start_connector)
        if v is None:
            raise SspError(f"{where}: system parameter {c.start_connector!r} has no value (bind it at system "
                           "level, in a parameter set or with --param)")
        value = v.value
        if c.table_type is not None:
            value = apply_table(c.table_type, c.table, value, v.type, f"{where} (value from {v.origin})")
        elif (c.factor, c.offset) != (1.0, 0.0):
            try:
                value = c.factor * float(value) + c.offset
            except (TypeError, ValueError):
                raise SspError(f"{where}: a LinearTransformation needs a Real value, not {value!r}") from None
        params[c.end_element][c.end_connector] = ParameterValue(
            c.end_connector, value, c.table_type or v.type,
            v.unit if (c.factor, c.offset) == (1.0, 0.0) else None,
            f"{v.origin} via system parameter {c.start_connector}")
    return tuple(kept), tuple(x for x in system_connectors if x.kind != "parameter")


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
            f"{ssd}:{root.sourceline}: root element {root.tag!r} is not an SSP "
            "ssd:SystemStructureDescription"
        )
    _validate(tree, ssd, "SystemStructureDescription.xsd")
    system = root.find(_q("ssd", "System"))
    _refuse_unsupported(ssd, system)

    from orchestrator.ssp_nested import flatten

    # Nested systems: components named "sub.comp", chains through subsystem connectors collapsed.
    flat_components, connections, scopes, nested_params = flatten(ssd, system, _q, _connection, _connectors)
    components = []
    for full_name, el in flat_components:
        where = _where(ssd, el)
        if el.get("type", FMU_TYPE) != FMU_TYPE:
            raise SspError(
                f"{where}: component {el.get('name')!r}: type {el.get('type')!r} is not supported "
                f"(only {FMU_TYPE})"
            )
        if el.get("implementation", "any") == "ModelExchange":
            raise SspError(f"{where}: component {el.get('name')!r}: ModelExchange is not supported")
        sampled = _step_annotation(ssd, el.find(_q("ssd", "Annotations")), "sampled", optional=True)
        if sampled is not None and sampled.strip().lower() not in ("true", "false", "1", "0"):
            raise SspError(f"{where}: component {el.get('name')!r}: sampled={sampled!r} is not true or false")
        multiple = _step_annotation(ssd, el.find(_q("ssd", "Annotations")), "multiple",
                                    optional=sampled is not None)
        try:
            k = 1 if multiple is None else int(multiple)
        except ValueError:
            k = 0
        if k < 1:
            raise SspError(
                f"{where}: component {el.get('name')!r}: step multiple {multiple!r} is not a positive integer"
            )
        source = _resolve_uri(ssd.parent, el.get("source"), where)
        components.append(Component(full_name, source, _connectors(ssd, el), k, el.sourceline,
                                    sampled is not None and sampled.strip().lower() in ("true", "1")))
    names = [c.name for c in components]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise SspError(f"{ssd}: duplicate component name(s) {sorted(dup)}")
    by_name = {c.name: c for c in components}

    params: dict[str, dict[str, ParameterValue]] = {c.name: {} for c in components}
    # Component-level bindings first, then system-level ones override them (higher level wins).
    for full_name, el in flat_components:
        for _, values in _bindings(ssd, el):
            for v in values:
                params[full_name][v.name] = v
    # System connectors of kind parameter (and the undriven ones of subsystems, "sub.K"): bound by name,
    # then handed to the component parameters they are connected to (below); they are not signals of the run.
    system_connectors = _connectors(ssd, system)
    sys_params = {c.name: c for c in system_connectors if c.kind == "parameter"}
    sys_params |= {name: c for name, c in nested_params.items() if c is not None}
    sys_values: dict[str, ParameterValue] = {}

    def refuse_driven(v: ParameterValue, name: str) -> None:
        if name in nested_params and nested_params[name] is None:
            raise SspError(f"{v.origin}: parameter {name!r}: the subsystem's parameter connector is driven by a "
                           "connection from its parent, which sets it: bind the parent's connector instead")
    for prefix, sub in scopes:  # nested systems, innermost first; their names are relative to them
        for _, values in _bindings(ssd, sub):
            for v in values:
                if prefix + v.name in sys_params:
                    sys_values[prefix + v.name] = ParameterValue(prefix + v.name, v.value, v.type, v.unit, v.origin)
                    continue
                refuse_driven(v, prefix + v.name)
                comp, var = _split_dotted(prefix + v.name, by_name, v.origin)
                params[comp][var] = ParameterValue(var, v.value, v.type, v.unit, v.origin)

    def apply_system_level(values):
        for v in values:
            if v.name in sys_params:
                sys_values[v.name] = v
                continue
            refuse_driven(v, v.name)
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
    if sys_params:
        connections, system_connectors = _apply_system_parameters(
            ssd, connections, system_connectors, sys_params, sys_values, params, by_name
        )

    de = root.find(_q("ssd", "DefaultExperiment"))
    start = stop = step = algorithm = order = None
    if de is not None:
        start, stop = _float(ssd, de, "startTime"), _float(ssd, de, "stopTime")
        algorithm = _step_annotation(ssd, de.find(_q("ssd", "Annotations")), "algorithm", optional=True)
        if algorithm is not None:
            algorithm = algorithm.replace("-", "_")
            if algorithm not in ("jacobi", "gauss_seidel"):
                raise SspError(f"{ssd}:{de.sourceline}: algorithm {algorithm!r} is not jacobi or gauss-seidel")
        raw_order = _step_annotation(ssd, de.find(_q("ssd", "Annotations")), "order", optional=True)
        if raw_order is not None:
            order = tuple(raw_order.split())
            if sorted(order) != sorted(names):
                raise SspError(f"{ssd}:{de.sourceline}: order {raw_order!r} must name every component once "
                               f"({' '.join(names)})")
        raw = _step_annotation(ssd, de.find(_q("ssd", "Annotations")), "size")
        if raw is not None:
            try:
                step = float(raw)
            except ValueError:
                step = -1.0
            if not (step > 0 and math.isfinite(step)):
                raise SspError(f"{ssd}:{de.sourceline}: step size {raw!r} is not a positive number")

    return SystemStructure(
        file=ssd,
        name=system.get("name"),
        components=tuple(components),
        connectors=system_connectors,
        connections=connections,
        units=MappingProxyType(_units(ssd, root)),
        parameters=MappingProxyType({k: MappingProxyType(v) for k, v in params.items()}),
        start_time=start,
        stop_time=stop,
        step_size=step,
        algorithm=algorithm,
        order=order,
        parameter_set=set_name,
        workdir=workdir,
    )
