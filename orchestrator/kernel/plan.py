"""The compiled plan of a :class:`orchestrator.master.Master`, and the kernel calls that run it.

:func:`compile_plan` turns the master's per-component compiled calls (``Master._compiled``: the ctypes
functions of each FMU's shared library, its component handle, its port buffers and value references, the
signal slots and (factor, offset) of every value) and its multi-rate schedule into the C structures of
kernel.c. :class:`KernelPlan` runs macro steps through the kernel and turns a stop into the exception the
Python path (:meth:`Master.step`) raises, with the same message.

The kernel writes into the master's own signal vector and port buffers, so :meth:`Master.sample`,
:meth:`Master.system_outputs` and the Python path see one state; switching between kernel and Python
steps in one run is allowed.
"""

from __future__ import annotations

import ctypes
import os
import warnings

import numpy as np

from orchestrator.errors import FmuStepError
from orchestrator.kernel.build import KernelUnavailable, load_library

__all__ = ["compile_plan", "KernelPlan", "kernel_requested", "CHUNK_STEPS"]

#: Steps per kernel call in :meth:`KernelPlan.run`: between calls Python handles signals (Ctrl-C, SIGTERM).
CHUNK_STEPS = 2048
_TYPES = {"Real": 0, "Integer": 1, "Boolean": 2}
_TYPE_NAMES = {v: k for k, v in _TYPES.items()}
_ABI_VERSION = 1
_WARNED: set[str] = set()

_p = ctypes.c_void_p
_i64, _i32, _f64 = ctypes.c_int64, ctypes.c_int32, ctypes.c_double


class _Port(ctypes.Structure):
    _fields_ = [("fn", _p), ("vr", _p), ("buffer", _p), ("slots", _p), ("factor", _p), ("offset", _p),
                ("n", _i64), ("type", _i32), ("transform", _i32)]


class _Component(ctypes.Structure):
    _fields_ = [("instance", _p), ("do_step", _p), ("inputs", _p), ("outputs", _p),
                ("n_inputs", _i64), ("n_outputs", _i64), ("multiple", _i64)]


class _Plan(ctypes.Structure):
    _fields_ = [("components", _p), ("schedule", _p), ("schedule_start", _p), ("signals", _p), ("crumb", _p),
                ("record_slots", _p), ("record_factor", _p), ("record_offset", _p),
                ("t0", _f64), ("h", _f64), ("n_components", _i64), ("period", _i64), ("n_inputs", _i64),
                ("n_record", _i64), ("gauss_seidel", _i32), ("reserved", _i32)]


class _Report(ctypes.Structure):
    _fields_ = [("steps_done", _i64), ("component", _i64), ("time", _f64), ("code", _i32),
                ("function", _i32), ("type", _i32), ("status", _i32)]


def kernel_requested(option) -> bool | None:
    """Resolve ``Master(kernel=...)``: True = required, False = off, None = automatic.

    Automatic means on unless the environment variable ``ROTORCOSIM_KERNEL`` is ``0`` (or ``false``,
    ``no``, ``off``); ``ROTORCOSIM_KERNEL=1`` makes the kernel required.
    """
    if option is not None:
        return bool(option)
    env = os.environ.get("ROTORCOSIM_KERNEL", "").strip().lower()
    if env in ("0", "false", "no", "off"):
        return False
    if env in ("1", "true", "yes", "on"):
        return True
    return None


def _address(obj) -> int:
    return ctypes.cast(obj, ctypes.c_void_p).value or 0


def _array_address(a: np.ndarray) -> int:
    return a.__array_interface__["data"][0]


def _why_not(master) -> str | None:
    """Why the master's components cannot run in the kernel, or None."""
    from orchestrator.master import Master

    for method in ("_push", "_pull", "step"):  # run() through the kernel would bypass an overridden step
        if getattr(type(master), method) is not getattr(Master, method):
            return f"{type(master).__name__} overrides Master.{method} (per-step Python work)"
    if getattr(master, "_string_io", None) or getattr(master, "_table_io", None):  # Python-side values
        return "the system has String signals or mapping tables on signal connections (Python path)"
    for entry in master._compiled:
        inst = entry[2]
        fns = [entry[4]] + [port[0] for port in entry[5]] + [port[0] for port in entry[6]]
        if not isinstance(entry[3], ctypes.c_void_p) or not all(isinstance(f, ctypes._CFuncPtr) for f in fns):
            return f"component {inst.name!r} is not called through ctypes function pointers"
    return None


def compile_plan(master, option=None):
    """A :class:`KernelPlan` for ``master`` (after :meth:`Master._compile`), or None for the Python path.

    Parameters
    ----------
    master : Master
    option : bool or None
        As ``Master(kernel=...)`` (see :func:`kernel_requested`).

    Raises
    ------
    FmuStepError
        The kernel was required (``kernel=True`` or ``ROTORCOSIM_KERNEL=1``) but cannot be used.
    """
    wanted = kernel_requested(option)
    if wanted is False:
        return None
    reason = _why_not(master)
    lib = None
    if reason is None:
        try:
            lib = load_library()
            if lib.rc_kernel_version() != _ABI_VERSION:
                reason = f"kernel library ABI {lib.rc_kernel_version()} != {_ABI_VERSION}"
        except KernelUnavailable as exc:
            reason = str(exc)
    if reason is not None:
        if wanted:
            raise FmuStepError(f"the compiled stepping kernel cannot run this system: {reason}")
        if reason not in _WARNED and "overrides" not in reason and "ctypes" not in reason and "String" not in reason:
            _WARNED.add(reason)
            warnings.warn(f"compiled stepping kernel unavailable, using the Python master: {reason}",
                          RuntimeWarning, stacklevel=3)
        return None
    return KernelPlan(master, lib)


class KernelPlan:
    """The C plan of one master (valid until the master recompiles at its next initialize)."""

    def __init__(self, master, lib):
        self._keep = []  # every array and structure the C side points into
        self._run = lib.rc_run
        self._run.argtypes = [_p, _i64, _i64, _p, _p, _p, _p]
        self._run.restype = ctypes.c_int
        compiled = master._compiled
        comps = (_Component * max(len(compiled), 1))()
        for c, entry in zip(comps, compiled, strict=False):
            _, k, _, handle, do_step, ins, outs = entry
            in_ports = self._ports([self._input_port(x) for x in ins])
            out_ports = self._ports([self._output_port(x) for x in outs])
            c.instance, c.do_step = handle.value, _address(do_step)
            c.inputs, c.outputs = ctypes.addressof(in_ports), ctypes.addressof(out_ports)
            c.n_inputs, c.n_outputs, c.multiple = len(ins), len(outs), int(k)
        schedule = np.array([i for active in master._schedule for i, _ in active], dtype=np.int32)
        start = np.cumsum([0] + [len(active) for active in master._schedule]).astype(np.int64)
        self._keep += [comps, schedule, start]
        plan = _Plan()
        plan.components = ctypes.addressof(comps)
        plan.schedule = _array_address(schedule) if schedule.size else 0
        plan.schedule_start = _array_address(start)
        plan.signals = ctypes.addressof(master._csig)
        plan.t0, plan.h = master._t0, master.step_size
        plan.n_components, plan.period = len(compiled), master._period
        plan.n_inputs = master._n_inputs
        plan.gauss_seidel = int(master.algorithm == "gauss_seidel")
        self._plan, self._plan_ptr = plan, ctypes.addressof(plan)
        self._report = _Report()
        self._report_ptr = ctypes.addressof(self._report)
        self._times = np.zeros(len(compiled))
        self._times_ptr = _array_address(self._times)
        self._row = np.zeros(max(master._n_inputs, 1))
        self._row_ptr = _array_address(self._row)
        self._record_probe = None
        self._crumb, self._own_crumb = None, (ctypes.c_double * 4)()
        self._set_record((np.zeros(0, dtype=np.intp), None, None))

    # ---------------------------------------------------------------------------------------- set-up
    def _ports(self, ports):
        arr = (_Port * max(len(ports), 1))(*ports)
        self._keep.append(arr)
        return arr

    def _ints(self, values) -> int:
        a = np.ascontiguousarray(values, dtype=np.int64)
        self._keep.append(a)
        return _array_address(a) if a.size else 0

    def _floats(self, values) -> int:
        a = np.ascontiguousarray(values, dtype=np.float64)
        self._keep.append(a)
        return _array_address(a) if a.size else 0

    def _input_port(self, entry) -> _Port:
        fset, vr, c_n, buf, type_, pairs, src, _, factor, offset = entry
        n = c_n.value
        # Master._push applies factor/offset to every Real value of a small port (pairs, identity included:
        # -0.0 * 1.0 + 0.0 is +0.0) and to a large one only when the connection is not the identity.
        transform = type_ == "Real" and (pairs is not None or factor is not None)
        f = [p[2] for p in pairs] if pairs is not None else (np.ones(n) if factor is None else factor)
        o = [p[3] for p in pairs] if pairs is not None else (np.zeros(n) if offset is None else offset)
        slots = [p[1] for p in pairs] if pairs is not None else src
        return _Port(_address(fset), _address(vr), _address(buf), self._ints(slots), self._floats(f),
                     self._floats(o), n, _TYPES[type_], int(transform))

    def _output_port(self, entry) -> _Port:
        fget, vr, c_n, buf, type_, pairs, dst, _ = entry
        slots = [p[1] for p in pairs] if pairs is not None else dst
        return _Port(_address(fget), _address(vr), _address(buf), self._ints(slots), 0, 0, c_n.value,
                     _TYPES[type_], 0)

    def _set_record(self, probe) -> None:
        if probe is self._record_probe:
            return
        slots, factor, offset = probe
        self._plan.record_slots = self._ints(slots)
        self._plan.record_factor = 0 if factor is None else self._floats(factor)
        self._plan.record_offset = 0 if offset is None else self._floats(offset)
        self._plan.n_record = len(slots)
        self._record_probe = probe

    # ------------------------------------------------------------------------------------------- run
    def _call(self, master, n_steps: int, inputs_ptr: int, record_ptr: int) -> None:
        times = self._times
        crumb = getattr(master, "crumb", None)
        if crumb is None:
            crumb = self._own_crumb
        if crumb is not self._crumb:  # simulate() may hand the master a shared-memory breadcrumb
            self._crumb = crumb
            self._plan.crumb = ctypes.addressof(crumb)
        code = self._run(self._plan_ptr, master._n, n_steps, inputs_ptr, record_ptr, self._times_ptr,
                         self._report_ptr)
        report = self._report
        master._n += report.steps_done
        acc = master._acc
        for i, dt in enumerate(times.tolist()):
            acc[i] += dt
        times[:] = 0.0
        if code:
            self._raise(master, report)

    def step(self, master, inputs) -> None:
        """One macro step (:meth:`Master.step`)."""
        if inputs is None:
            self._call(master, 1, 0, 0)
        else:
            self._row[: master._n_inputs] = inputs
            self._call(master, 1, self._row_ptr, 0)

    def run(self, master, n_steps: int, inputs, out: np.ndarray, probe) -> None:
        """Steps 1 .. n_steps of :meth:`Master.run`: ``inputs`` rows 1.. and ``out`` rows 1.. (C order)."""
        self.advance(master, n_steps, None if inputs is None else inputs[1:], out[1:], probe)

    def advance(self, master, n_steps: int, inputs, record, probe) -> None:
        """``n_steps`` macro steps (:meth:`Master.advance`).

        ``inputs``: None or C-ordered float64 rows, row j = the system inputs at t_{n+j+1}; ``record``: None
        or C-ordered float64 rows, row j = the values of ``probe`` after step n + j.
        """
        self._set_record(probe)
        base_out = 0 if record is None else _array_address(record)
        width = 0 if record is None else record.shape[1] * 8
        base_in = 0 if inputs is None else _array_address(inputs)
        row_in = 0 if inputs is None else inputs.shape[1] * 8
        done = 0
        while done < n_steps:
            chunk = min(CHUNK_STEPS, n_steps - done)
            self._call(master, chunk, base_in + done * row_in if base_in else 0,
                       base_out + done * width if base_out else 0)
            done += chunk

    def _raise(self, master, report: _Report):
        h = master.step_size
        if report.code == 2:  # non-finite value: the Python path's own message
            t = master._t0 + master._n * h
            master._check_finite(t + h, f" (after the step from t={t:.9g} s)")
            raise FmuStepError(f"non-finite value after the step from t={t:.9g} s")
        entry = master._compiled[report.component]
        inst = entry[2]
        function = ("fmi2Set{}", "fmi2DoStep", "fmi2Get{}")[report.function].format(_TYPE_NAMES[report.type])
        inst.check(report.status, function, report.time)
        raise FmuStepError(f"component {inst.name!r}: {function} returned status {report.status} "
                           f"at t={report.time:.9g} s")
