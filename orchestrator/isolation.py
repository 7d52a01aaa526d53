"""Crash isolation and watchdog: run a co-simulation in a child process that may die without taking us along.

An FMU is foreign native code: it can segfault, call ``exit()`` or never return from ``fmi2DoStep``. In
the master's own process any of these ends rotorcosim without a word. :func:`simulate_isolated` runs the
same :func:`orchestrator.master.simulate` in a child process (``spawn``: nothing of the parent's state,
no FMU library loaded before) and watches it from this one:

* the child writes each finished row into shared memory and keeps a breadcrumb there (``Master.crumb``:
  the last completed row, the component and FMI call in progress, the time of the step; calls outside the
  hot loop through :attr:`orchestrator.fmu.FmuInstance.trace`), four stores per component and step;
* this process appends the finished rows to the CSV every :data:`orchestrator.master.FLUSH_SECONDS` and
  keeps the side-car status (:mod:`orchestrator.results`), so whatever happens to the child, the CSV holds
  every finished step;
* if the child dies, the error names the component, the call and the time from the breadcrumb, and the
  signal (``SIGSEGV``) or exit status; if the breadcrumb does not move for ``step_timeout`` seconds the
  child is killed and the error says so (:class:`FmuCrash`);
* SIGINT/SIGTERM reach this process, which stops the child, writes the rows and ends with
  :class:`orchestrator.interrupts.RunInterrupted` (exit 130/143).

The in-process path (:func:`orchestrator.master.simulate`) stays the default of ``rotorcosim run``: the
child costs a process start and the loading of the system (about a second), not a slower loop.
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing as mp
import os
import signal
import time as _time
from pathlib import Path
from types import MappingProxyType

import numpy as np

from fmus.errors import RotorcosimError
from orchestrator import errors as _errors
from orchestrator.errors import FmuStepError
from orchestrator.interrupts import RunInterrupted, interruptible
from orchestrator.results import CoSimResult, CsvWriter, write_status

__all__ = ["FmuCrash", "simulate_isolated", "describe_crumb", "DEFAULT_STEP_TIMEOUT", "LOAD_TIMEOUT"]

#: Seconds one FMI call (or one macro step of a single component) may take before the run is killed.
DEFAULT_STEP_TIMEOUT = 600.0
#: Seconds the child may take to start and load the system before its first FMI call.
LOAD_TIMEOUT = 300.0
#: How often the watching process looks at the child [s].
POLL_S = 0.05
#: FMI calls outside the hot loop, in the breadcrumb's encoding (``-2 - 64 i - index``).
_CALLS = (
    "instantiate",
    "setupExperiment",
    "setReal",
    "setInteger",
    "setBoolean",
    "setString",
    "enterInitializationMode",
    "exitInitializationMode",
    "reset",
    "terminate",
)
_HOT_CALLS = ("fmi2Set* (its inputs)", "fmi2DoStep", "fmi2Get* (its outputs)")


class FmuCrash(FmuStepError):
    """The process hosting the FMUs died (signal, exit) or hung past the step timeout."""


def describe_crumb(crumb, order) -> str:
    """Say which component and call the breadcrumb points at.

    Parameters
    ----------
    crumb : sequence of 4 float
        ``[last row, call code, t, spare]`` (see :attr:`orchestrator.master.Master.crumb`).
    order : sequence of str
        Component names in the master's plan order.

    Returns
    -------
    str
        E.g. ``"component 'hostile': fmi2DoStep at t=0.25 s"``.
    """
    code, t = crumb[1], crumb[2]
    at = f" at t={t:.9g} s" if math.isfinite(t) else ""
    if code >= 0:
        i, call = divmod(int(code), 3)
        if i < len(order):
            return f"component {order[i]!r}: {_HOT_CALLS[call]}{at}"
    elif code <= -2:
        i, call = divmod(int(-2 - code), 64)
        if i < len(order) and call < len(_CALLS):
            return f"component {order[i]!r}: fmi2{_CALLS[call][0].upper()}{_CALLS[call][1:]}{at}"
    return "while loading the system (before any FMU call)"


def _rebuild(kind: str, message: str) -> RotorcosimError:
    cls = getattr(_errors, kind, None)
    if kind in ("DefinitionError", "RunInterrupted") or not (
        isinstance(cls, type) and issubclass(cls, RotorcosimError)
    ):
        cls = RotorcosimError  # same one line and exit code; these classes take other arguments
    return cls(message)


def _child(conn, path, load_kw, sim_kw, order, rows_raw, shape, crumb_raw, u):
    """Child process: load the system and simulate into the shared rows; report the outcome on ``conn``."""
    # Ctrl-C reaches the whole process group: the watching process decides, the child carries on.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    crumb = (ctypes.c_double * 4).from_buffer(crumb_raw)
    rows = np.frombuffer(rows_raw, dtype=np.float64).reshape(shape)
    index = {name: i for i, name in enumerate(order)}
    codes = {name: k for k, name in enumerate(_CALLS)}

    def trace(component, function, t):
        crumb[1] = -2.0 - 64 * index.get(component, 0) - codes.get(function, 0)
        crumb[2] = t

    from orchestrator.fmu import FmuInstance
    from orchestrator.master import load_system, simulate

    FmuInstance.trace = trace
    try:
        system = load_system(path, **load_kw)
        try:
            result = simulate(system, inputs=None if u is None else _Inputs(u, system), buffer=rows,
                              crumb=crumb, **sim_kw)
        finally:
            system.close()
        conn.send(("done", {"stopped_early": result.stopped_early, "step_time": dict(result.step_time),
                            "wall_time": result.wall_time, "rows": len(result.time)}))
    except RotorcosimError as exc:
        conn.send(("error", type(exc).__name__, str(exc)))
    except BaseException as exc:  # noqa: BLE001 - reported as one line by the watching process
        conn.send(("error", "FmuError", f"{type(exc).__name__}: {exc}"))
    conn.close()
    # Skip interpreter teardown: freeing some FMUs at exit crashes (pythonfmu), after the work is done.
    os._exit(0)


class _Inputs(dict):
    """The input matrix computed by the parent, as simulate's ``inputs`` mapping of columns."""

    def __init__(self, u, system):
        super().__init__({name: u[:, i] for i, name in enumerate(system.inputs)})


def simulate_isolated(
    path,
    *,
    stop_time: float,
    step_size: float,
    algorithm: str = "jacobi",
    start_time: float = 0.0,
    parameter_set: str | None = None,
    overrides=None,
    inputs=None,
    record=None,
    result_file=None,
    step_timeout: float = DEFAULT_STEP_TIMEOUT,
    handle_signals: bool = False,
    progress: bool = False,
) -> CoSimResult:
    """:func:`orchestrator.master.simulate` in a watched child process.

    Parameters
    ----------
    path : path-like
        The system, as for :func:`orchestrator.master.load_system`.
    stop_time, step_size, algorithm, start_time, record, result_file
        As for :func:`orchestrator.master.simulate`.
    parameter_set, overrides
        As for :func:`orchestrator.master.load_system`.
    inputs : dict, optional
        System input name -> callable ``f(t)`` or array; evaluated in this process.
    step_timeout : float, optional
        Seconds without progress of the breadcrumb (one FMI call, or one component's step) before the
        child is killed [s].
    handle_signals : bool, optional
        End cleanly on SIGINT/SIGTERM (command-line use).
    progress : bool, optional
        Show a tqdm progress bar (on this process's stderr), driven by the child's breadcrumb: the child
        reports each finished row in shared memory, so the bar costs it nothing.

    Returns
    -------
    CoSimResult

    Raises
    ------
    FmuCrash
        The child died or hung; names component, call, time and signal/exit status/timeout, and where the
        partial results are.
    RunInterrupted
        SIGINT/SIGTERM with ``handle_signals``.
    RotorcosimError
        Any error of the run itself (same message as in-process).
    """
    from orchestrator.master import FLUSH_SECONDS, Master, _input_matrix, load_system, n_steps_for

    if not (step_timeout > 0 and math.isfinite(step_timeout)):
        raise RotorcosimError(f"--step-timeout: must be a positive number of seconds, not {step_timeout!r}")
    n_steps = n_steps_for(start_time, stop_time, step_size)
    load_kw = {"parameter_set": parameter_set, "overrides": overrides}
    # Wiring, record names and the plan order come from this process (no FMU code runs here).
    with load_system(path, **load_kw) as system:
        master = Master(system, step_size=step_size, algorithm=algorithm, record=record)
        names, order = master.record_names, master.order
        strings = master.string_record_names + (master.string_input_names if inputs else ())
        if strings:  # the shared rows are float64; String values would be lost on the way back
            raise RotorcosimError(f"{system.structure.file}: String signals ({', '.join(strings)}) are not carried "
                                  "out of an isolated run; run it in-process (without --isolate)")
        time = start_time + np.arange(n_steps + 1) * step_size
        u = _input_matrix(system, inputs, time) if inputs else None
    ctx = mp.get_context("spawn")
    shape = (n_steps + 1, len(names))
    rows_raw = ctx.RawArray(ctypes.c_double, max(shape[0] * shape[1], 1))
    crumb_raw = ctx.RawArray(ctypes.c_double, 4)
    crumb = (ctypes.c_double * 4).from_buffer(crumb_raw)
    crumb[0], crumb[1], crumb[2] = -1.0, -1.0, float("nan")
    rows = np.frombuffer(rows_raw, dtype=np.float64)[: shape[0] * shape[1]].reshape(shape)
    sim_kw = {"stop_time": stop_time, "step_size": step_size, "algorithm": algorithm,
              "start_time": start_time, "record": record}
    meta = {"start_time_s": start_time, "stop_time_s": stop_time, "step_size_s": step_size,
            "system": str(path), "isolated": True}
    writer = None
    if result_file is not None:
        writer = CsvWriter(result_file, names)
        write_status(result_file, complete=False, reason="running", rows=0, **meta)
    parent_conn, child_conn = ctx.Pipe(duplex=False)
    proc = ctx.Process(
        target=_child,
        args=(child_conn, str(path), load_kw, sim_kw, order, rows_raw, shape, crumb_raw, u),
        name="rotorcosim-fmu-host",
        daemon=True,
    )
    flushed = 0
    message = None
    failure: RotorcosimError | None = None
    bar = None

    def show_progress(rows: int) -> None:
        # The bar starts with the child's first row, so the child's start-up does not count as slow stepping.
        nonlocal bar
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=n_steps, unit="step", mininterval=0.5)
        if rows - 1 > bar.n:
            bar.update(rows - 1 - bar.n)  # the rows after row 0 are finished steps

    def ready() -> int:
        return int(crumb[0]) + 1

    def flush(upto: int) -> None:
        nonlocal flushed
        if writer is not None and upto > flushed:
            guard.critical = True  # a signal now waits for the rows to be whole
            writer.write(time[flushed:upto], rows[flushed:upto])
            flushed = upto
            guard.critical = False

    with interruptible(handle_signals) as guard:
        try:
            proc.start()
            child_conn.close()
            key, changed = None, _time.monotonic()
            next_flush = changed + FLUSH_SECONDS
            while True:
                if parent_conn.poll(POLL_S):
                    try:
                        message = parent_conn.recv()
                    except EOFError:
                        message = None
                    break
                if not proc.is_alive():
                    break
                now = _time.monotonic()
                new_key = (crumb[0], crumb[1], crumb[2])
                if new_key != key:
                    key, changed = new_key, now
                limit = LOAD_TIMEOUT if crumb[1] == -1 and crumb[0] < 0 else step_timeout
                if now - changed > max(limit, step_timeout):
                    where = describe_crumb(crumb, order)
                    proc.kill()
                    failure = FmuCrash(
                        f"{where} did not return within {step_timeout:g} s (--step-timeout); the FMU "
                        "process was killed"
                    )
                    break
                if progress and ready() > 0:
                    show_progress(ready())
                if now >= next_flush:
                    flush(ready())
                    guard.check()
                    next_flush = now + FLUSH_SECONDS
        except RunInterrupted as exc:
            failure = exc
        finally:
            if proc.is_alive() and message is None:
                proc.kill()
            proc.join(5.0)
            if progress and message is not None and message[0] == "done":
                show_progress(message[1]["rows"])
            if bar is not None:
                bar.close()
    if failure is None and message is None:
        code = proc.exitcode
        how = (f"died from {signal.Signals(-code).name}" if code is not None and code < 0
               else f"exited with status {code}")
        failure = FmuCrash(f"{describe_crumb(crumb, order)}: the FMU process {how}")
    elif failure is None and message[0] == "error":
        failure = _rebuild(message[1], message[2])
        if guard.signum is not None:
            failure = RunInterrupted(guard.signum)
    done = ready()
    if failure is None:
        done = message[1]["rows"]
    flush(done)
    if writer is not None:
        writer.close()
        stopped = None if failure is not None else message[1]["stopped_early"]
        reason = str(failure) if failure is not None else stopped
        write_status(result_file, complete=failure is None and stopped is None, reason=reason, rows=done,
                     last_time_s=float(time[done - 1]) if done else None, **meta)
    if failure is not None:
        if writer is not None:
            where = (f"results up to t={time[done - 1]:.9g} s are in {writer.path} (marked incomplete)"
                     if done else f"no results were written to {writer.path}")
            # The child's own errors already name the file they were given: here the file is ours.
            failure.args = (f"{failure}; {where}",)
        raise failure
    info = message[1]
    return CoSimResult(
        time=time[:done].copy(),
        names=tuple(names),
        values=rows[:done].copy(),
        step_time=MappingProxyType(info["step_time"]),
        wall_time=info["wall_time"],  # the child's stepping loop, as in-process (not the process start)
        stopped_early=info["stopped_early"],
        result_file=None if result_file is None else Path(result_file),
    )


# ------------------------------------------------------------------------------------- sweep workers
# A Dask worker process is already a child that may die: a crash takes down the worker, Dask reschedules
# the point, and after ``allowed-failures`` deaths the client gets KilledWorker, which says nothing about
# the FMU. Each worker process here keeps a file-backed breadcrumb (mmap: the hot loop's four stores go to
# memory that outlives the process) in a folder of the client's, so the client can name the component,
# call and time of every death; a watchdog thread in the worker ends a point stuck in one call.

_CRUMB_BYTES = 4096
_ORDER_AT, _LABEL_AT = 32, 2048


class ProcessCrumb:
    """This process's file-backed breadcrumb: ``values`` (4 doubles as :attr:`Master.crumb`), plan order,
    label of the point in progress."""

    def __init__(self, folder: str):
        import mmap

        self.folder = folder
        self.path = Path(folder) / f"{os.getpid()}.crumb"
        with open(self.path, "wb") as fh:
            fh.write(b"\0" * _CRUMB_BYTES)
        self._fh = open(self.path, "r+b")
        self.map = mmap.mmap(self._fh.fileno(), _CRUMB_BYTES)
        self.values = (ctypes.c_double * 4).from_buffer(self.map)
        self.values[0], self.values[1], self.values[2], self.values[3] = -1.0, -1.0, float("nan"), 0.0
        self.order: tuple = ()

    def _put(self, at: int, size: int, text: str) -> None:
        data = text.encode("utf-8")[: size - 4]
        self.map[at : at + 4] = len(data).to_bytes(4, "little")
        self.map[at + 4 : at + 4 + len(data)] = data

    def set_order(self, order) -> None:
        """Record the plan order of the master about to run (decodes the component index)."""
        self.order = tuple(order)
        self._put(_ORDER_AT, _LABEL_AT - _ORDER_AT, "\n".join(self.order))

    def set_label(self, label: str) -> None:
        """Record which point this process works on ('' when idle)."""
        self._put(_LABEL_AT, _CRUMB_BYTES - _LABEL_AT, label)


def _read_crumb(path: Path) -> tuple[list, tuple, str]:
    import struct

    data = path.read_bytes()
    values = list(struct.unpack("<4d", data[:32]))

    def text(at):
        n = int.from_bytes(data[at : at + 4], "little")
        return data[at + 4 : at + 4 + n].decode("utf-8", "replace")

    order = tuple(x for x in text(_ORDER_AT).split("\n") if x)
    return values, order, text(_LABEL_AT)


_PROCESS: ProcessCrumb | None = None


def process_crumb() -> ProcessCrumb | None:
    """The breadcrumb of this worker process, while a guarded sweep point runs here (else None)."""
    return _PROCESS


def _watchdog(crumb: ProcessCrumb, timeout: float) -> None:
    """Worker-side: end the process when the breadcrumb stays put for ``timeout`` s during a point."""
    import threading

    def watch():
        key, since = None, _time.monotonic()
        while True:
            _time.sleep(min(0.5, timeout / 4))
            v = crumb.values
            busy = crumb.map[_LABEL_AT : _LABEL_AT + 4] != b"\0\0\0\0"
            new = (v[0], v[1], v[2], busy)
            now = _time.monotonic()
            if new != key or not busy or v[1] == -1:
                key, since = new, now
            elif now - since > timeout:
                v[3] = timeout  # tells the client that the watchdog, not a crash, ended the process
                crumb.map.flush()
                os._exit(70)

    threading.Thread(target=watch, name="rotorcosim-watchdog", daemon=True).start()


def _guarded_call(item, *, fn, folder: str, step_timeout: float):
    """Run ``fn(point)`` for ``item = (index, point)`` with this process's breadcrumb active."""
    global _PROCESS
    index, point = item
    if _PROCESS is None or _PROCESS.folder != folder:
        from orchestrator.fmu import FmuInstance

        _PROCESS = ProcessCrumb(folder)
        _watchdog(_PROCESS, step_timeout)
        codes = {name: k for k, name in enumerate(_CALLS)}
        crumb = _PROCESS

        def trace(component, function, t):
            i = crumb.order.index(component) if component in crumb.order else 0
            crumb.values[1] = -2.0 - 64 * i - codes.get(function, 0)
            crumb.values[2] = t

        FmuInstance.trace = trace
    _PROCESS.values[0], _PROCESS.values[1], _PROCESS.values[2] = -1.0, -1.0, float("nan")
    _PROCESS.set_label(str(index))
    try:
        return fn(point)
    finally:
        _PROCESS.set_label("")


class SweepGuard:
    """Client side of guarded sweep points (context manager; see :func:`sweep_guard`).

    Attributes
    ----------
    fn : callable
        Picklable wrapper to map over :attr:`points` instead of the original function.
    points : list of (int, point)
        The points with their index.
    """

    def __init__(self, fn, points, step_timeout: float = DEFAULT_STEP_TIMEOUT):
        import functools
        import tempfile

        self.folder = tempfile.mkdtemp(prefix="rotorcosim-crumbs-")
        self.points = list(enumerate(points))
        self.fn = functools.partial(_guarded_call, fn=fn, folder=self.folder, step_timeout=float(step_timeout))

    def lost(self, index: int) -> str:
        """Why the point ``index`` was given up: its worker process died (component, call, time if known)."""
        deaths = []
        for path in sorted(Path(self.folder).glob("*.crumb")):
            try:
                values, order, label = _read_crumb(path)
            except OSError:
                continue
            if label == str(index):
                what = describe_crumb(values, order)
                if values[3] > 0:
                    what += f" did not return within {values[3]:g} s (step timeout; the worker was ended)"
                deaths.append(what)
        if not deaths:
            return ("its worker process died, and no breadcrumb of this point is on this machine (it had not "
                    "started, or its worker ran on another machine): crash, exit() or out of memory")
        return f"its worker process died {len(deaths)} time(s) on this point; last: {deaths[-1]}"

    def close(self) -> None:
        """Remove the breadcrumb folder."""
        import shutil

        shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def sweep_guard(fn, points, *, step_timeout: float = DEFAULT_STEP_TIMEOUT) -> SweepGuard:
    """Guard the points of a sweep: map ``guard.fn`` over ``guard.points``; on KilledWorker for point i,
    ``guard.lost(i)`` says what died where.

    Examples
    --------
    >>> with sweep_guard(fn, points) as guard:                     # doctest: +SKIP
    ...     futures = client.map(guard.fn, guard.points, pure=False)
    ...     ...  # KilledWorker for point i -> RunFailure(i, guard.lost(i))
    """
    return SweepGuard(fn, points, step_timeout)
