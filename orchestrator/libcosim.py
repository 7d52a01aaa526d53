"""Bridge to libcosim (PyPI ``libcosimpy``): run the same system in a second, independent master.

libcosim's SSP loader understands a subset of SSP 1.0, so :func:`export_flat` writes one it loads:

* no system-level connectors: connections to system outputs are dropped (those outputs are recorded from
  their source connector, with the connection's transformation applied afterwards); a connection *from* a
  system input is refused, since libcosim cannot drive system inputs — put a source component in the
  system instead, or hold the system inputs at constants (``system_inputs={"name": value}``: each input
  they drive is then left unconnected and given the transformed value as its start value; our master
  feeds 0 to system inputs it is given nothing for);
* every component-to-component connection is kept, its linear transformation and the unit conversion
  folded into one ``ssc:LinearTransformation`` (connectors are written without units);
* the resolved parameter values (all bindings, parameter set, overrides) are written inline per component;
* step multiples are refused (no libcosim equivalent is written);
* FMI Enumeration variables are refused when the export would set or connect them: libcosim (FMI Library)
  ignores them with a warning, so their values would be lost without a word.

libcosim takes times as integer nanoseconds: the macro step must be a whole number of ns. Its fixed-step
algorithm couples like our ``jacobi`` scheme. It exposes no values before its first step, so the result
of :func:`run_libcosim` starts at ``t0 + h``. It hands each FMU the step
``to_double(t_n + h) - to_double(t_n)`` (its ``slave_instance::do_step``), which differs from ``h`` by a few
ulps from the third step on; an FMU whose discretization depends on the step (a ZOH matrix exponential)
then departs from our master at rounding level, and an unstable closed loop amplifies that (HMBTR under
Jacobi, ``tests/orchestrator/test_libcosim_hmbtr.py``).

A crash inside libcosim kills the process: :func:`run_libcosim_isolated` runs it in a subprocess
(``python -m orchestrator.libcosim``) and reads the CSV back.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from orchestrator.errors import FmuError, WiringError
from orchestrator.fmu import start_values
from orchestrator.master import System, load_system, n_steps_for
from orchestrator.results import CoSimResult, read_csv

__all__ = ["export_flat", "run_libcosim", "run_libcosim_isolated", "step_size_ns"]

_HEADER = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    "<ssd:SystemStructureDescription "
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
    'version="1.0" name={name}>\n'
)


def step_size_ns(step_size: float) -> int:
    """The macro step in integer nanoseconds; ValueError-free check that it is exactly representable."""
    ns = round(step_size * 1e9)
    if ns < 1 or abs(ns * 1e-9 - step_size) > 1e-12 * step_size:
        raise WiringError(
            f"step size {step_size} s is not a whole number of nanoseconds (libcosim's time unit)"
        )
    return int(ns)


def _value_xml(type_: str, value) -> str:
    if type_ == "Real":
        return f'<ssv:Real value="{float(value)!r}"/>'
    if type_ == "Integer":
        return f'<ssv:Integer value="{int(value)}"/>'
    if type_ == "Boolean":
        return f'<ssv:Boolean value="{"true" if value else "false"}"/>'
    return f"<ssv:String value={quoteattr(str(value))}/>"


def _held_inputs(system: System, system_inputs) -> dict[str, list]:
    """Per component: (Variable, value) start values for the inputs driven by constant system inputs."""
    s = system.structure
    if system_inputs is not None:
        unknown = sorted(set(system_inputs) - set(system.inputs))
        if unknown:
            raise WiringError(f"{s.file}: {unknown} are not system inputs (those are {list(system.inputs)})")
    held: dict[str, list] = {}
    for link in system.links:
        if link.start_element is not None or link.end_element is None:
            continue
        if system_inputs is None or link.start_connector not in system_inputs:
            raise WiringError(
                f"{s.file}: system input {link.start!r} drives {link.end!r}; libcosim cannot "
                "drive system-level inputs (excite the system from a source component instead, "
                "or hold it constant with system_inputs=)"
            )
        var = system.descriptions[link.end_element].variables[link.end_connector]
        value = system_inputs[link.start_connector]
        if var.type == "Real":
            value = link.factor * float(value) + link.offset
        held.setdefault(link.end_element, []).append((var, value))
    return held


def export_flat(system: System, out_dir: str | Path, *, system_inputs=None) -> Path:
    """Write the system as an SSP subset libcosim loads (see the module docstring).

    Parameters
    ----------
    system : System
        From :func:`orchestrator.master.load_system`, with its parameter set and overrides: the
        resolved values are written inline.
    out_dir : path-like
        Directory to write ``SystemStructure.ssd`` and ``resources/*.fmu`` into.
    system_inputs : mapping of str to value, optional
        Constant value of every system input (``dict.fromkeys(system.inputs, 0.0)`` reproduces our
        master run without inputs). The component inputs they drive are left unconnected and given
        ``factor * value + offset`` (with the unit conversion) as start value. Without it, a system
        input that drives a component is refused.

    Returns
    -------
    pathlib.Path
        The directory.

    Raises
    ------
    WiringError
        A system input drives a component and ``system_inputs`` is not given or lacks it, a name in
        ``system_inputs`` is not a system input, or a component has a step multiple.
    """
    s = system.structure
    held = _held_inputs(system, system_inputs)
    out = Path(out_dir)
    (out / "resources").mkdir(parents=True, exist_ok=True)
    copies: dict[Path, str] = {}
    components = []
    for comp in s.components:
        if comp.step_multiple != 1:
            raise WiringError(
                f"{s.file}: component {comp.name!r} has step multiple {comp.step_multiple}; "
                "the libcosim export supports single-rate systems only"
            )
        desc = system.descriptions[comp.name]
        if desc.path not in copies:
            copies[desc.path] = f"resources/{len(copies)}_{desc.path.name}"
            shutil.copyfile(desc.path, out / copies[desc.path])
        used = {ln.start_connector for ln in system.links if ln.start_element == comp.name and ln.end_element}
        used |= {ln.end_connector for ln in system.links if ln.end_element == comp.name and ln.start_element}
        conns = "".join(
            f'<ssd:Connector name={quoteattr(v)} kind="{desc.variables[v].causality}">'
            f"<ssc:{desc.variables[v].type}/></ssd:Connector>"
            for v in sorted(used)
        )
        values = start_values(desc, comp.name, s.parameters[comp.name]) + held.get(comp.name, [])
        enums = sorted({var.name for var, _ in values if var.items is not None}
                       | {v for v in used if desc.variables[v].items is not None})
        if enums:
            raise WiringError(
                f"{s.file}: component {comp.name!r}: {', '.join(map(repr, enums))} "
                f"{'is an FMI Enumeration' if len(enums) == 1 else 'are FMI Enumerations'}, which libcosim "
                "ignores (it would drop the value set or connected here): the libcosim export cannot carry it"
            )
        params = "".join(
            f"<ssv:Parameter name={quoteattr(var.name)}>{_value_xml(var.type, value)}</ssv:Parameter>"
            for var, value in values
        )
        bindings = (
            "<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>"
            '<ssv:ParameterSet version="1.0" name="resolved">'
            f"<ssv:Parameters>{params}</ssv:Parameters>"
            "</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>"
            if params
            else ""
        )
        connectors = f"<ssd:Connectors>{conns}</ssd:Connectors>" if conns else ""
        components.append(
            f"<ssd:Component name={quoteattr(comp.name)} source={quoteattr(copies[desc.path])}>"
            f"{connectors}{bindings}</ssd:Component>"
        )
    connections = []
    for ln in system.links:
        if ln.table:  # not written by this export: refused rather than dropped
            raise WiringError(f"{s.file}:{ln.line}: connection {ln.start} -> {ln.end}: its mapping table is not "
                              "supported by the libcosim export")
        if ln.start_element is None or ln.end_element is None:
            continue
        transform = (
            ""
            if (ln.factor, ln.offset) == (1.0, 0.0)
            else f'<ssc:LinearTransformation factor="{ln.factor!r}" offset="{ln.offset!r}"/>'
        )
        connections.append(
            f"<ssd:Connection startElement={quoteattr(ln.start_element)} "
            f"startConnector={quoteattr(ln.start_connector)} "
            f"endElement={quoteattr(ln.end_element)} "
            f"endConnector={quoteattr(ln.end_connector)}>{transform}</ssd:Connection>"
        )
    conn_block = f"<ssd:Connections>{''.join(connections)}</ssd:Connections>" if connections else ""
    text = (
        _HEADER.format(name=quoteattr(s.name or "system"))
        + f"<ssd:System name={quoteattr(s.name or 'system')}><ssd:Elements>{''.join(components)}"
        f"</ssd:Elements>{conn_block}</ssd:System></ssd:SystemStructureDescription>\n"
    )
    (out / "SystemStructure.ssd").write_text(text, encoding="utf-8")
    return out


def _probes(system: System, names):
    """Per recorded name: (component, variable, factor, offset) of the connector libcosim can observe."""
    links_to = {ln.end: ln for ln in system.links}
    out = []
    for name in names:
        link = links_to.get(name)
        if link is not None and link.start_element is not None:
            out.append((link.start_element, link.start_connector, link.factor, link.offset))
            continue
        for comp in sorted(system.components, key=len, reverse=True):
            if name.startswith(comp + "."):
                var = name[len(comp) + 1 :]
                system.descriptions[comp].variable(var, component=comp)
                out.append((comp, var, 1.0, 0.0))
                break
        else:
            raise WiringError(
                f"{system.structure.file}: cannot record {name!r} in libcosim (a system output "
                "fed by a component, or 'component.variable')"
            )
    return out


def run_libcosim(
    system: System | str | Path,
    *,
    stop_time: float,
    step_size: float,
    record=None,
    start_time: float = 0.0,
    parameter_set: str | None = None,
    system_inputs=None,
) -> CoSimResult:
    """Run ``system`` in libcosim (in this process) and record variables after every step.

    Parameters
    ----------
    system : System or path-like
        A loaded system or anything :func:`load_system` accepts.
    stop_time, step_size : float
        [s]; the step must be a whole number of nanoseconds.
    record : sequence of str, optional
        Names as for :func:`orchestrator.master.simulate` (default: system outputs).
    start_time : float
        Only 0 is supported (libcosim's SSP execution starts at 0).
    parameter_set : str, optional
        As for :func:`load_system`; only with a path (a loaded system has its parameters resolved).
    system_inputs : mapping of str to value, optional
        Constant system inputs, as for :func:`export_flat`.

    Returns
    -------
    CoSimResult
        Rows at ``h, 2h, ..., stop_time`` (libcosim exposes no values before its first step).
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    own = not isinstance(system, System)
    if own:
        system = load_system(system, parameter_set=parameter_set)
    elif parameter_set is not None:
        raise WiringError("parameter_set applies to a path; a loaded System has its parameters resolved")
    workdir = Path(tempfile.mkdtemp(prefix="rotorcosim-libcosim-"))
    try:
        if start_time != 0.0:
            raise WiringError("the libcosim bridge runs from t = 0 only")
        n_steps = n_steps_for(start_time, stop_time, step_size)
        names = tuple(record) if record is not None else system.outputs
        probes = _probes(system, names)
        export_flat(system, workdir, system_inputs=system_inputs)
        log_output_level(CosimLogLevel.ERROR)
        try:
            execution = CosimExecution.from_ssp_file(str(workdir), step_size=step_size_ns(step_size))
        except AssertionError as exc:
            raise FmuError(f"libcosim could not load the exported system {workdir}: {exc}") from None
        index = {
            (i.name.decode() if isinstance(i.name, bytes) else i.name): i.index
            for i in execution.slave_infos()
        }
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        per_slave: dict[int, list] = {}
        for col, (comp, var, _, _) in enumerate(probes):
            vr = system.descriptions[comp].variables[var].vr
            per_slave.setdefault(index[comp], []).append((col, vr))
        factor = np.array([p[2] for p in probes])
        offset = np.array([p[3] for p in probes])
        rows = np.empty((n_steps, len(names)))
        for n in range(n_steps):
            if not execution.step(1):
                raise FmuError(f"libcosim failed at step {n} (t={n * step_size:.9g} s)")
            for slave, cols in per_slave.items():
                values = observer.last_real_values(slave, [vr for _, vr in cols])
                for (col, _), value in zip(cols, values, strict=True):
                    rows[n, col] = value
        rows = rows * factor + offset
        time = start_time + np.arange(1, n_steps + 1) * step_size
        return CoSimResult(time=time, names=names, values=rows)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
        if own:
            system.close()


def run_libcosim_isolated(
    path: str | Path,
    *,
    stop_time: float,
    step_size: float,
    record=None,
    timeout: float = 600.0,
    parameter_set: str | None = None,
    system_inputs=None,
) -> CoSimResult:
    """:func:`run_libcosim` in a subprocess, so that a libcosim crash cannot kill the caller.

    ``system_inputs`` values must be numbers (they pass through the command line as ``repr``).

    Raises
    ------
    FmuError
        The subprocess failed or crashed (its exit code or signal and last stderr line are quoted).
    """
    with tempfile.TemporaryDirectory(prefix="rotorcosim-libcosim-") as tmp:
        csv = Path(tmp) / "libcosim.csv"
        cmd = [
            sys.executable,
            "-m",
            "orchestrator.libcosim",
            str(path),
            "--stop-time",
            repr(stop_time),
            "--step",
            repr(step_size),
            "--out",
            str(csv),
        ]
        for name in record or ():
            cmd += ["--record", name]
        if parameter_set is not None:
            cmd += ["--parameter-set", parameter_set]
        for name, value in (system_inputs or {}).items():
            cmd += ["--input", f"{name}={float(value)!r}"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
        if proc.returncode != 0 or not csv.exists():
            last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
            how = f"signal {-proc.returncode}" if proc.returncode < 0 else f"exit code {proc.returncode}"
            raise FmuError(f"libcosim run of {path} failed ({how}): {last}")
        result = read_csv(csv)
    return CoSimResult(time=result.time, names=result.names, values=result.values)


def main(argv=None) -> int:
    """``python -m orchestrator.libcosim SYSTEM --stop-time T --step H --out FILE.csv [--record NAME]
    [--parameter-set NAME] [--input NAME=VALUE]``."""
    parser = argparse.ArgumentParser(prog="python -m orchestrator.libcosim")
    parser.add_argument("system")
    parser.add_argument("--stop-time", type=float, required=True)
    parser.add_argument("--step", type=float, required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--record", action="append")
    parser.add_argument("--parameter-set")
    parser.add_argument("--input", action="append", metavar="NAME=VALUE", help="constant system input")
    args = parser.parse_args(argv)
    inputs = None
    if args.input:
        inputs = {}
        for item in args.input:
            name, sep, value = item.partition("=")
            if not sep:
                parser.error(f"--input {item!r}: expected NAME=VALUE")
            inputs[name] = float(value)
    from fmus.errors import RotorcosimError

    try:
        result = run_libcosim(
            args.system,
            stop_time=args.stop_time,
            step_size=args.step,
            record=args.record,
            parameter_set=args.parameter_set,
            system_inputs=inputs,
        )
    except RotorcosimError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    result.to_csv(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
