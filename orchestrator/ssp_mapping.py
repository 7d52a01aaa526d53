"""SSP parameter mappings (``ssd:ParameterMapping``: an ``.ssm`` file or an inline ``ssm:ParameterMapping``).

A mapping renames the parameters of a binding's source and may transform their values before they are
applied: each ``ssm:MappingEntry source="a" target="b"`` applies source parameter ``a`` to ``b``; an optional
``ssc:LinearTransformation`` gives ``b = factor * a + offset`` (Real parameters only). Parameters without an
entry are applied by their own names (with the binding's prefix handling). Mapping transformations of other
kinds (Boolean/Integer/Enumeration) are refused with file and line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from orchestrator.errors import SspError

__all__ = ["MappingEntry", "read_mapping"]


@dataclass(frozen=True)
class MappingEntry:
    """``target = factor * source + offset`` (factor/offset for Real values)."""

    source: str
    target: str
    factor: float = 1.0
    offset: float = 0.0
    line: int | None = None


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
        for child in e:
            if not isinstance(child.tag, str) or etree.QName(child).localname == "Annotations":
                continue
            local = etree.QName(child).localname
            if local != "LinearTransformation":
                raise SspError(f"{at}: mapping entry {e.get('source')!r}: ssc:{local} is not supported "
                               "(only ssc:LinearTransformation)")
            try:
                factor, offset = float(child.get("factor", "1")), float(child.get("offset", "0"))
            except ValueError:
                raise SspError(f"{at}: LinearTransformation factor/offset is not a number") from None
            if not (math.isfinite(factor) and math.isfinite(offset)):
                raise SspError(f"{at}: LinearTransformation attribute factor={child.get('factor')!r} "
                               f"offset={child.get('offset')!r} is not finite")
        if e.get("source") in entries:
            raise SspError(f"{at}: parameter {e.get('source')!r} is mapped twice")
        entries[e.get("source")] = MappingEntry(e.get("source"), e.get("target"), factor, offset, e.sourceline)
    return entries
