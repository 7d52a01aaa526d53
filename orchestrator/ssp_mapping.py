"""SSP parameter mappings (``ssd:ParameterMapping``: an ``.ssm`` file or an inline ``ssm:ParameterMapping``).

A mapping renames the parameters of a binding's source and may transform their values before they are
applied: each ``ssm:MappingEntry source="a" target="b"`` applies source parameter ``a`` to ``b``; an optional
transformation changes the value on the way:

* ``ssc:LinearTransformation``: ``b = factor * a + offset`` (Real parameters only);
* ``ssc:BooleanMappingTransformation``, ``ssc:IntegerMappingTransformation``,
  ``ssc:EnumerationMappingTransformation``: a table of ``ssc:MapEntry source="x" target="y"`` for Boolean,
  Integer and Enumeration values (the last by item name). The standard does not say what becomes of a value
  the table does not list; it is refused (file and line), never passed on unchanged by guess.

Parameters without an entry are applied by their own names (with the binding's prefix handling). The same
tables on an ``ssd:Connection`` from a parameter connector are applied when the system is read
(:func:`read_table`, :func:`apply_table`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from orchestrator.errors import SspError

__all__ = ["MappingEntry", "read_mapping", "read_table", "apply_table", "TABLES"]


def _boolean(raw: str) -> bool:
    """xs:boolean (true, false, 1, 0); ValueError otherwise."""
    word = raw.strip().lower()
    if word not in ("true", "false", "1", "0"):
        raise ValueError(raw)
    return word in ("true", "1")


#: Mapping-table transformation element -> (type of the values it maps, parser of a MapEntry attribute).
TABLES = {
    "BooleanMappingTransformation": ("Boolean", _boolean),
    "IntegerMappingTransformation": ("Integer", int),
    "EnumerationMappingTransformation": ("Enumeration", str),
}


@dataclass(frozen=True)
class MappingEntry:
    """``target = factor * source + offset`` (Real values), or ``target = table[source]`` (``table_type``
    values: Boolean, Integer or Enumeration item names)."""

    source: str
    target: str
    factor: float = 1.0
    offset: float = 0.0
    line: int | None = None
    table_type: str | None = None
    table: tuple = ()  # ((source value, target value), ...)
    origin: str = ""  # file:line of the entry (messages)

    @property
    def transforms(self) -> bool:
        """Whether the entry changes the value (not only the name)."""
        return (self.factor, self.offset) != (1.0, 0.0) or self.table_type is not None

    def apply(self, value, value_type: str | None, where: str):
        """The value mapped by this entry; SspError naming ``where`` and the entry for a wrong type or a value
        the table does not list."""
        if self.table_type is not None:
            return apply_table(self.table_type, self.table, value, value_type,
                               f"{where}: mapping of {self.source!r} ({self.origin})")
        if (self.factor, self.offset) != (1.0, 0.0):
            if value_type != "Real":
                raise SspError(f"{where}: mapping of {self.source!r}: a LinearTransformation needs a Real "
                               f"value, not {value_type}")
            return self.factor * value + self.offset
        return value


def read_table(child, origin, q) -> tuple[str, tuple]:
    """(value type, ((source, target), ...)) of the mapping-table element ``child`` (an ``ssc:*Mapping
    Transformation``); ``origin`` is the file (messages)."""
    local = etree.QName(child).localname
    table_type, parse_value = TABLES[local]
    rows = []
    for m in child.iterfind(q("ssc", "MapEntry")):
        try:
            rows.append((parse_value(m.get("source")), parse_value(m.get("target"))))
        except (AttributeError, TypeError, ValueError):
            raise SspError(f"{origin}:{m.sourceline}: ssc:MapEntry source={m.get('source')!r} "
                           f"target={m.get('target')!r}: not {table_type} values") from None
    sources = [a for a, _ in rows]
    if len(set(sources)) != len(sources):
        raise SspError(f"{origin}:{child.sourceline}: ssc:{local} lists a source value twice")
    return table_type, tuple(rows)


def apply_table(table_type: str, table: tuple, value, value_type: str | None, where: str):
    """``table[value]``; SspError starting with ``where`` for a value of another type or one the table does
    not list. ``value_type`` None (a ``--param`` string) is read as the table's type."""
    if value_type is None:
        try:
            value, value_type = TABLES[f"{table_type}MappingTransformation"][1](str(value)), table_type
        except ValueError:
            raise SspError(f"{where}: value {value!r} is not {table_type}") from None
    if value_type != table_type:
        article = "an" if table_type[0] in "AEIOU" else "a"
        raise SspError(f"{where}: an ssc:{table_type}MappingTransformation needs {article} {table_type} value, "
                       f"not {value_type}")
    for a, b in table:
        if a == value:
            return b
    raise SspError(f"{where}: value {value!r} is not in the mapping table "
                   f"(sources: {', '.join(repr(a) for a, _ in table)})")


def read_mapping(path: Path, element, *, q, validate, resolve, parse) -> dict[str, MappingEntry]:
    """The entries of the ``ssd:ParameterMapping`` ``element`` of the SSD ``path``, by source name.

    ``q``, ``validate``, ``resolve`` and ``parse`` are the SSD reader's helpers (Clark names, XSD validation,
    URI resolution below the SSD, safe XML parsing).
    """
    where = f"{path}:{element.sourceline}"
    kind = element.get("type", "application/x-ssp-parameter-mapping")
    if kind != "application/x-ssp-parameter-mapping":
        raise SspError(f"{where}: parameter mapping type {kind!r} is not supported")
    if element.get("source"):
        file = resolve(path.parent, element.get("source"), where)
        tree = parse(file)
        if tree.getroot().tag != q("ssm", "ParameterMapping"):
            raise SspError(f"{file}:{tree.getroot().sourceline}: root element is not ssm:ParameterMapping")
        validate(tree, file, "SystemStructureParameterMapping.xsd")
        root, origin = tree.getroot(), file
    else:
        root = element.find(q("ssm", "ParameterMapping"))
        if root is None:
            raise SspError(f"{where}: ssd:ParameterMapping has neither a source nor an inline ssm:ParameterMapping")
        origin = path
    entries: dict[str, MappingEntry] = {}
    for e in root.iterfind(q("ssm", "MappingEntry")):
        at = f"{origin}:{e.sourceline}"
        factor, offset = 1.0, 0.0
        table_type, table = None, ()
        for child in e:
            if not isinstance(child.tag, str) or etree.QName(child).localname == "Annotations":
                continue
            local = etree.QName(child).localname
            if local in TABLES:
                table_type, table = read_table(child, origin, q)
                continue
            if local != "LinearTransformation":
                raise SspError(f"{at}: mapping entry {e.get('source')!r}: ssc:{local} is not supported")
            try:
                factor, offset = float(child.get("factor", "1")), float(child.get("offset", "0"))
            except ValueError:
                raise SspError(f"{at}: LinearTransformation factor/offset is not a number") from None
            if not (math.isfinite(factor) and math.isfinite(offset)):
                raise SspError(f"{at}: LinearTransformation attribute factor={child.get('factor')!r} "
                               f"offset={child.get('offset')!r} is not finite")
        if e.get("source") in entries:
            raise SspError(f"{at}: parameter {e.get('source')!r} is mapped twice")
        entries[e.get("source")] = MappingEntry(e.get("source"), e.get("target"), factor, offset, e.sourceline,
                                                table_type, table, at)
    return entries
