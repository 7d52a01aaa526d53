"""Nested ``ssd:System`` elements, flattened into one level of components for the master.

A subsystem ``sub`` holding component ``ctrl`` becomes the component ``sub.ctrl`` (names are matched
longest-first wherever ``component.variable`` is parsed, so dotted component names are unambiguous). A
subsystem's connectors are pass-through points: every chain of connections ``source -> sub.u -> ... -> sink``
through subsystem connectors becomes one connection ``source -> sink`` whose ``ssc:LinearTransformation`` is the
composition of the chain's (``f2 (f1 x + o1) + o2``). Unit conversion is then applied once, from the source's
unit to the sink's: exact when the subsystem connectors carry no unit of their own or the source's unit.
A chain whose transformations would be applied in another unit than the source's (a subsystem connector with
a different unit and a transformation after it), or that suppresses unit conversion on only part of the way,
is refused with the file and line; so are a subsystem connector driven twice or not at all.

Parameter bindings of a subsystem name variables relative to it (``ctrl.Kp``); they are applied after the
component-level ones and before those of the enclosing systems (the higher level wins, as for the top level).

A subsystem connector of kind ``parameter`` that nothing drives in its parent is a parameter of the
subsystem: it takes its value from a binding (``K`` in the subsystem's own bindings, ``sub.K`` in an
enclosing system's, a parameter set or ``--param sub.K=...``) and hands it to the component parameters it
is connected to, exactly as a top-level parameter connector does; the flattened connections start at the
system connector ``sub.K``. One driven from the parent (``K -> sub.K``) is a pass-through like any other.
"""

from __future__ import annotations

from dataclasses import replace

from lxml import etree

from orchestrator.errors import SspError

__all__ = ["flatten"]


def _local(el) -> str | None:
    return etree.QName(el).localname if isinstance(el.tag, str) else None


def flatten(ssd, system, q, connection_of, connectors_of):
    """Flatten ``system`` (the top ``ssd:System``).

    Parameters
    ----------
    ssd : Path
        The SSD file (messages).
    system : lxml element
        The top-level ``ssd:System``.
    q : callable
        ``q(prefix, tag)`` -> Clark name.
    connection_of : callable
        ``connection_of(ssd, el) -> Connection`` (the reader's parser of one ``ssd:Connection``).
    connectors_of : callable
        ``connectors_of(ssd, el) -> tuple[Connector]``.

    Returns
    -------
    components : list of (full name, lxml Component element)
    connections : tuple of Connection
        Between components (full names) and top-level system connectors only.
    scopes : list of (prefix, lxml System element)
        Each nested system with its name prefix (``"sub."``), innermost first: their bindings, in order.
    parameters : dict of str to Connector or None
        Subsystem parameter connectors by dotted name (``"sub.K"``): the Connector when nothing drives it and
        it drives a component (bound by name), None when its parent drives it (a binding of it would be lost:
        refused by the reader).
    """
    components, raw, scopes = [], [], []
    virtual = {}  # (subsystem path, connector) -> Connector

    def walk(el, prefix):
        elements = el.find(q("ssd", "Elements"))
        subs = set()
        for child in elements if elements is not None else ():
            local = _local(child)
            if local == "Component":
                components.append((prefix + child.get("name"), child))
            elif local == "System":
                name = child.get("name")
                subs.add(name)
                path = prefix + name
                for c in connectors_of(ssd, child):
                    virtual[(path, c.name)] = c
                walk(child, path + ".")
                scopes.append((path + ".", child))
        conns = el.find(q("ssd", "Connections"))
        for c_el in conns.iterfind(q("ssd", "Connection")) if conns is not None else ():
            c = connection_of(ssd, c_el)

            def port(element, connector):
                if element is None:  # this system's own connector
                    return ("virtual", prefix[:-1], connector) if prefix else ("system", None, connector)
                if element in subs:
                    return ("virtual", prefix + element, connector)
                return ("component", prefix + element, connector)

            raw.append((port(c.start_element, c.start_connector), port(c.end_element, c.end_connector), c))

    walk(system, "")
    parameters = {}
    if not scopes:
        return components, tuple(c for _, _, c in raw), scopes, parameters
    drivers = {}
    for start, end, c in raw:
        if end[0] == "virtual":
            if end in drivers:
                raise SspError(f"{ssd}:{c.line}: subsystem connector {end[1]}.{end[2]} is driven twice "
                               f"(lines {drivers[end][2].line} and {c.line})")
            drivers[end] = (start, end, c)
            if virtual[(end[1], end[2])].kind == "parameter":
                parameters[f"{end[1]}.{end[2]}"] = None  # its parent sets it
    flat = []
    for start, end, c in raw:
        if end[0] == "virtual":
            continue  # reached through the chains below
        chain = [c]
        seen = set()
        while start[0] == "virtual":
            if start in seen:
                raise SspError(f"{ssd}:{c.line}: connections loop through subsystem connector {start[1]}.{start[2]}")
            seen.add(start)
            if start not in drivers and virtual[(start[1], start[2])].kind == "parameter":
                # A parameter of the subsystem: bound by name, handed on like a top-level parameter connector.
                name = f"{start[1]}.{start[2]}"
                parameters[name] = virtual[(start[1], start[2])]
                start = ("system", None, name)
                break
            if start not in drivers:
                raise SspError(f"{ssd}:{c.line}: subsystem connector {start[1]}.{start[2]} is not driven "
                               "(nothing is connected to it in its parent)")
            start, via, c_in = drivers[start]
            chain.insert(0, c_in)
            unit = virtual[(via[1], via[2])].unit
            if unit is not None and any((x.factor, x.offset) != (1.0, 0.0) for x in chain[1:]):
                raise SspError(
                    f"{ssd}:{c.line}: a LinearTransformation after subsystem connector {via[1]}.{via[2]} "
                    f"(unit {unit!r}) would apply in that unit; flattening applies it in the source's: "
                    "declare the transformation on the first connection of the chain"
                )
        tables = [x for x in chain if x.table_type is not None]
        if tables and (len(tables) > 1 or any((x.factor, x.offset) != (1.0, 0.0) for x in chain)):
            raise SspError(f"{ssd}:{c.line}: a chain through subsystem connectors may carry one mapping table "
                           "and no other transformation")
        suppress = {x.suppress_unit_conversion for x in chain}
        if len(suppress) > 1:
            raise SspError(f"{ssd}:{c.line}: suppressUnitConversion differs along the chain through subsystem "
                           "connectors; set it on every connection of the chain or none")
        factor, offset = 1.0, 0.0
        for x in chain:  # x_out = f (x_in) + o, applied in order
            factor, offset = x.factor * factor, x.factor * offset + x.offset
        flat.append(replace(
            c,
            start_element=start[1],
            start_connector=start[2],
            end_element=end[1],
            end_connector=end[2],
            factor=factor,
            offset=offset,
            suppress_unit_conversion=suppress.pop(),
            table_type=tables[0].table_type if tables else None,
            table=tables[0].table if tables else (),
        ))
    scopes.sort(key=lambda s: -s[0].count("."))  # innermost first
    return components, tuple(flat), scopes, parameters
