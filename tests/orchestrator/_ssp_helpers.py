"""Writers of small SSD/SSV files for the orchestrator tests (imported as a plain module)."""

from __future__ import annotations

from pathlib import Path

# ---------------------------------------------------------------------------------------- SSD writing
HEADER = ('<?xml version="1.0" encoding="UTF-8"?>\n'
          '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"'
          ' xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"'
          ' xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
          ' xmlns:rc="urn:rotorcosim" version="1.0" name="test">\n')


def connector(name, kind, type_="Real", unit=None) -> str:
    """One ssd:Connector element."""
    unit_attr = f' unit="{unit}"' if unit else ""
    typed = f"<ssc:{type_}{unit_attr}/>" if type_ else ""
    return f'<ssd:Connector name="{name}" kind="{kind}">{typed}</ssd:Connector>'


#: Connectors of the Gain and Accumulator test FMUs (one input u, one output y).
GAIN_IO = (connector("u", "input"), connector("y", "output"))


def inline_parameters(values: dict) -> str:
    """An ssd:ParameterBindings block holding an inline ssv:ParameterSet of Real values."""
    params = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>'
                     for k, v in values.items())
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="1.0" name="inline"><ssv:Parameters>{params}</ssv:Parameters>'
            '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')


def component(name, source, connectors=(), *, parameters=None, multiple=None, bindings="") -> str:
    """One ssd:Component element (source is written as given, relative to the SSD)."""
    conns = f"<ssd:Connectors>{''.join(connectors)}</ssd:Connectors>" if connectors else ""
    if parameters:
        bindings = inline_parameters(parameters)
    ann = ""
    if multiple is not None:
        ann = (f'<ssd:Annotations><ssc:Annotation type="org.rotorcosim.step"><rc:Step multiple="{multiple}"/>'
               '</ssc:Annotation></ssd:Annotations>')
    return f'<ssd:Component name="{name}" source="{source}">{conns}{bindings}{ann}</ssd:Component>'


def connection(start, end, *, factor=None, offset=None, extra="") -> str:
    """One ssd:Connection from dotted ``start`` to dotted ``end`` (no dot = system connector)."""
    def attrs(dotted, which):
        element, _, conn = dotted.rpartition(".")
        return (f' {which}Element="{element}"' if element else "") + f' {which}Connector="{conn}"'

    body = ""
    if factor is not None or offset is not None:
        body = (f'<ssc:LinearTransformation factor="{1.0 if factor is None else factor!r}"'
                f' offset="{0.0 if offset is None else offset!r}"/>')
    return f"<ssd:Connection{attrs(start, 'start')}{attrs(end, 'end')}{extra}>{body}</ssd:Connection>"


def write_ssd(directory: Path, components, connections=(), *, system_connectors=(), units="",
              step=None, stop=None, system_bindings="", elements_extra="") -> Path:
    """Write ``directory/SystemStructure.ssd`` and return its path."""
    directory.mkdir(parents=True, exist_ok=True)
    sys_conns = f"<ssd:Connectors>{''.join(system_connectors)}</ssd:Connectors>" if system_connectors else ""
    conns = f"<ssd:Connections>{''.join(connections)}</ssd:Connections>" if connections else ""
    experiment = ""
    if step is not None or stop is not None:
        stop_attr = f' stopTime="{stop!r}"' if stop is not None else ""
        ann = ""
        if step is not None:
            ann = (f'<ssd:Annotations><ssc:Annotation type="org.rotorcosim.step"><rc:Step size="{step!r}"/>'
                   '</ssc:Annotation></ssd:Annotations>')
        experiment = f'<ssd:DefaultExperiment startTime="0.0"{stop_attr}>{ann}</ssd:DefaultExperiment>'
    text = (HEADER + f'<ssd:System name="sys">{sys_conns}{system_bindings}<ssd:Elements>'
            f"{''.join(components)}{elements_extra}</ssd:Elements>{conns}</ssd:System>{units}{experiment}"
            "</ssd:SystemStructureDescription>\n")
    path = directory / "SystemStructure.ssd"
    path.write_text(text, encoding="utf-8")
    return path
