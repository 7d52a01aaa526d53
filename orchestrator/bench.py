"""Throughput figures of the co-simulation: our master, the monolithic limit and libcosim on one system.

Three runs of the same closed loop, from the same parameter values, over ``n = (stop - start) / h``
communication steps:

* **ours** -- :class:`orchestrator.master.Master` with the system's coupling scheme (HMBTR: Gauss-Seidel);
  only :meth:`Master.run` is timed (FMU loading, instantiation and initialization are not), best of
  ``repeat`` runs; the runs reuse the instances through fmi2Reset.
* **monolithic** -- the same loop as one discrete state space (``loop_from_system(...).state_space()``,
  the analytic model built from the same parameter objects) stepped in a tight numpy loop
  ``x = A x + B u; y = C x + D u``: the cost of the arithmetic alone, the limit no co-simulation reaches.
* **libcosim** -- the flattened export of :func:`orchestrator.libcosim.export_flat` (system inputs
  removed, as libcosim cannot drive them) stepped by libcosim's fixed-step algorithm, which couples like
  our Jacobi scheme; only ``execution.step(n)`` is timed, in a subprocess (a libcosim crash kills its
  process). The like-for-like reference is our Jacobi run of the same flattened system (same scheme, same
  trajectory, same FMU work); ``libcosim_ratio`` is libcosim's wall time over that one.

Beside these, :func:`bench_system` builds the **native** (C) variant of the system's FMUs
(:func:`native_variant`: every FMU kind that fmus/native has, into a temporary copy of the example) and,
at each communication step asked for (default: 200 us = the HMBTR controller period Ts, Ts/4 and Ts/10),
times in the same run: the Python master and the compiled stepping kernel (:mod:`orchestrator.kernel`) on
the pythonfmu FMUs and on the native ones, libcosim and our kernel (both Jacobi, flattened system) on the
native FMUs, and the monolithic loop both in numpy and in C (``orchestrator/kernel/statespace.c``, the
periodic state space of the analytic loop model at that step). It also checks that the kernel and the Python
master give the same outputs bit for bit on each loop.

Ratios > 1 mean "ours is faster", except ``*monolithic_ratio*`` (ours / monolithic: lower is better).
Wall times are ``time.perf_counter`` differences [s]. The loop table also gives each loop's CPU time
(``time.process_time`` of the process that ran it, ``cpu_us_per_step``, ``ratios_cpu``): on a shared,
overloaded machine the wall time includes the time the process waited for a core, the CPU time does not.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from fmus.errors import RotorcosimError
from orchestrator.errors import FmuError, WiringError

__all__ = [
    "GOALS",
    "bench_system",
    "time_master",
    "profile_master",
    "time_monolithic",
    "time_libcosim",
    "flat_system",
    "machine_info",
    "native_variant",
    "fmu_variant",
    "NATIVE_GOALS",
]

#: Goals of the performance issue: real-time factor on one core, and speed-up over libcosim.
GOALS = {"real_time_factor": 10.0, "libcosim_ratio": 5.0}
#: Goals of the native-FMU issue, at the first step asked for (200 us): (value, "min" or "max").
NATIVE_GOALS = {
    "native_real_time_factor": (25.0, "min"),  # native FMUs, our master (kernel), declared scheme
    "native_libcosim_ratio": (1.0, "min"),  # libcosim / ours on the same native FMUs, both Jacobi
    "native_monolithic_ratio": (3.0, "max"),  # ours (native, kernel) / the monolithic loop in C
}


# ---------------------------------------------------------------------------------------------- checks
def check_fmus_installed(path) -> None:
    """FmuError naming the first missing FMU, with the command that builds and installs them."""
    from orchestrator.ssp import read_ssp

    structure = read_ssp(path)
    try:
        missing = [c for c in structure.components if not Path(c.source).is_file()]
    finally:
        structure.cleanup()
    if missing:
        raise FmuError(
            f"component {missing[0].name!r}: FMU not installed ({missing[0].source}); the benchmark needs "
            "the built FMUs: run 'rotorcosim build-fmus' (it installs them into examples/*/resources/)"
        )


def machine_info() -> dict:
    """CPU count, 1-minute load average, Python and platform, UTC date: where a figure was measured."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "date_utc": datetime.now(UTC).strftime("%Y-%m-%d %H:%M"),
        "cpus": os.cpu_count(),
        "load_average_1min": load,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
    }


# ------------------------------------------------------------------------------------------ our master
def time_master(
    system, *, n_steps: int, step_size: float, algorithm: str, repeat: int = 3, kernel: bool | None = None
) -> dict:
    """Best-of-``repeat`` wall time of :meth:`Master.run` over ``n_steps`` steps, with zero system inputs.

    Parameters
    ----------
    kernel : bool, optional
        ``Master(kernel=...)``: None = automatic (the compiled kernel when it can run), False = the Python
        path, True = the kernel.

    Returns
    -------
    dict
        ``wall_time_s`` (best run) [s], ``runs_s`` (every run) [s], ``do_step_s`` per component in the best
        run [s], ``final`` system outputs after the best run, ``outputs`` (every row of the best run),
        ``kernel`` (whether the compiled kernel ran), ``cpu_time_s`` (least CPU time of the runs) [s].
    """
    from orchestrator.master import Master

    runs, cpus, best = [], [], None
    with Master(system, step_size=step_size, algorithm=algorithm, kernel=kernel) as master:
        for r in range(repeat):
            if r:
                master.reset()
            master.initialize(0.0, stop_time=n_steps * step_size)
            before = master.timing()
            c0, t0 = time.process_time(), time.perf_counter()
            y = master.run(n_steps)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            runs.append(wall)
            cpus.append(cpu)
            if best is None or wall < best[0]:
                after = master.timing()
                best = (wall, {k: after[k] - before[k] for k in after}, y)
        used = master._kernel is not None
    return {
        "wall_time_s": best[0],
        "runs_s": runs,
        "do_step_s": best[1],
        "final": dict(zip(system.outputs, map(float, best[2][-1]), strict=True)),
        "outputs": best[2],
        "kernel": used,
        "cpu_time_s": min(cpus),
    }


def profile_master(system, *, n_steps: int, step_size: float, algorithm: str) -> dict:
    """Per-component cost of one macro step, split into set (copy + fmi2SetReal), doStep and get.

    Steps the components one at a time through the master's compiled per-component calls (the same ones
    :meth:`Master.step` makes), timing each phase; ``get`` includes the outputs the FMU computes lazily
    on fmi2GetReal. The components step one after another in the master's order, each with its inputs
    set just before its step (Gauss-Seidel style, whatever ``algorithm`` the master was built with). Also
    times repeated raw fmi2SetReal/fmi2GetReal calls with no step in between, which is pythonfmu's
    per-call overhead (C++ -> Python -> C++, with the FMU's getter of a cached value), and the master's
    own share (:meth:`Master.run` against a bare loop over the same calls).

    Returns
    -------
    dict
        ``components``: ``{name: {"set_us", "do_step_us", "get_us"}}`` [us per macro step];
        ``raw_call_us``: ``{name: {"set", "get"}}`` [us per call]; ``run_us_per_step``,
        ``bare_calls_us_per_step``, ``master_overhead_us_per_step`` [us per macro step]. Empty dicts if
        the master's internals this relies on have changed (the profile is a measurement aid, not an
        interface).
    """
    from orchestrator.master import Master

    clock = time.perf_counter
    out = {"components": {}, "raw_call_us": {}}
    with Master(system, step_size=step_size, algorithm=algorithm) as master:
        master.initialize(0.0, stop_time=n_steps * step_size)
        try:
            entries = [(master._plan_list[e[0]].name, e) for e in master._compiled]
            push, pull = master._push, master._pull
        except AttributeError:
            return out
        t = 0.0
        acc = {name: [0.0, 0.0, 0.0] for name, _ in entries}
        for n in range(n_steps):
            t = n * step_size
            for name, entry in entries:  # Gauss-Seidel order; the HMBTR loop stays physical
                a = clock()
                push(entry, t)
                b = clock()
                entry[4](entry[3], t, step_size, 1)
                c = clock()
                pull(entry, t + step_size)
                d = clock()
                s = acc[name]
                s[0] += b - a
                s[1] += c - b
                s[2] += d - c
        for name, (s, st, g) in acc.items():
            out["components"][name] = {
                "set_us": 1e6 * s / n_steps,
                "do_step_us": 1e6 * st / n_steps,
                "get_us": 1e6 * g / n_steps,
            }
        out["raw_call_us"] = {name: _raw_calls(entry, 2000) for name, entry in entries}
        out.update(_master_overhead(master, entries, n_steps=n_steps, step_size=step_size))
    return out


def _master_overhead(master, entries, *, n_steps: int, step_size: float, rounds: int = 2) -> dict:
    """Best :meth:`Master.run` against the best bare loop over the same per-component calls [us/step].

    The bare loop makes only the push / doStep / pull calls, in the same order, without the master's
    timers, NaN check, scheduling and output gathering; the rounds alternate so that both see the same load.
    """
    push, pull, clock = master._push, master._pull, time.perf_counter
    best_run = best_bare = np.inf
    for _ in range(rounds):
        master.reset()
        master.initialize(0.0, stop_time=n_steps * step_size)
        t0 = clock()
        master.run(n_steps)
        best_run = min(best_run, clock() - t0)
        master.reset()
        master.initialize(0.0, stop_time=n_steps * step_size)
        t0 = clock()
        for n in range(n_steps):
            t = n * step_size
            for _, entry in entries:
                push(entry, t)
                entry[4](entry[3], t, step_size, 1)
                pull(entry, t + step_size)
        best_bare = min(best_bare, clock() - t0)
    return {
        "run_us_per_step": 1e6 * best_run / n_steps,
        "bare_calls_us_per_step": 1e6 * best_bare / n_steps,
        "master_overhead_us_per_step": 1e6 * (best_run - best_bare) / n_steps,
    }


def _raw_calls(entry, n: int) -> dict:
    """us per fmi2SetReal / fmi2GetReal on the component's first ports, repeated with no step between."""
    handle, clock = entry[3], time.perf_counter
    res = {}
    for key, ports in (("set", entry[5]), ("get", entry[6])):
        if not ports:
            continue
        fn, vr, c_n, buf = ports[0][:4]
        t0 = clock()
        for _ in range(n):
            fn(handle, vr, c_n, buf)
        res[key] = 1e6 * (clock() - t0) / n
    return res


# ---------------------------------------------------------------------------------------- monolithic
def time_monolithic(system, *, n_steps: int, step_size: float, algorithm: str, repeat: int = 3) -> dict:
    """Best-of-``repeat`` wall time of the loop as one discrete state space, stepped in numpy and in C.

    The model is the analytic loop model of the co-simulation at ``step_size``
    (``loop_from_system(...).periodic_system()``: one phase per macro step of the controller period, the
    same state size at every phase; a single phase when the step is the period). The state starts at 1e-6
    in every entry (the value does not change the cost); inputs are zero, as in :func:`time_master`.
    Outputs are written into a preallocated array, as the master does.

    Returns
    -------
    dict
        ``wall_time_s`` (numpy loop) [s], ``compiled_wall_time_s`` (the C loop of
        orchestrator/kernel/statespace.c, None if it cannot be compiled here) [s], ``states``, ``phases``,
        ``spectral_radius`` of the map over one period, ``compiled_max_deviation`` (C against numpy,
        largest output difference relative to the largest output).
    """
    from orchestrator.linear_providers import loop_from_system

    loop = loop_from_system(system, step_size=step_size, algorithm=algorithm)
    if hasattr(loop, "periodic_system"):
        phases = loop.periodic_system().phases
    else:
        ss = loop.state_space()
        phases = ((ss.A, ss.B, ss.C, ss.D),)
    phases = [tuple(np.ascontiguousarray(np.asarray(m, dtype=float)) for m in ph) for ph in phases]
    u = np.zeros((n_steps + 1, phases[0][1].shape[1]))
    best, best_cpu, y_np = np.inf, np.inf, None
    for _ in range(repeat):
        wall, y_np, cpu = _step_state_space(phases, u)
        best, best_cpu = min(best, wall), min(best_cpu, cpu)
    compiled, compiled_cpu, deviation = None, None, None
    try:
        for _ in range(repeat):
            wall, y_c, cpu = _step_state_space_c(phases, u)
            compiled = wall if compiled is None else min(compiled, wall)
            compiled_cpu = cpu if compiled_cpu is None else min(compiled_cpu, cpu)
        deviation = float(np.max(np.abs(y_c - y_np)) / max(np.max(np.abs(y_np)), 1e-300))
    except Exception:  # noqa: BLE001 - KernelUnavailable / OSError: the numpy figure still stands
        compiled = None
    monodromy = np.eye(phases[0][0].shape[0])
    for A, _, _, _ in phases:
        monodromy = A @ monodromy
    return {
        "wall_time_s": best,
        "cpu_time_s": best_cpu,
        "compiled_wall_time_s": compiled,
        "compiled_cpu_time_s": compiled_cpu,
        "compiled_max_deviation": deviation,
        "states": int(phases[0][0].shape[0]),
        "phases": len(phases),
        "spectral_radius": float(np.max(np.abs(np.linalg.eigvals(monodromy))) ** (1.0 / len(phases))),
    }


def _step_state_space(phases, u) -> tuple[float, np.ndarray]:
    """Wall time [s], outputs and CPU time [s] of ``y_n = C x + D u_n; x = A x + B u_n`` over
    ``len(u) - 1`` steps (phase ``n mod len(phases)``)."""
    n_steps, period = len(u) - 1, len(phases)
    nx, ny = phases[0][0].shape[0], phases[0][2].shape[0]
    x, ax, bu = np.full(nx, 1e-6), np.empty(nx), np.empty(nx)
    y, du = np.empty((n_steps, ny)), np.empty(ny)
    dot, add = np.dot, np.add
    c0, t0 = time.process_time(), time.perf_counter()
    for n in range(n_steps):
        A, B, C, D = phases[n % period]
        dot(C, x, out=y[n])
        dot(D, u[n + 1], out=du)
        y[n] += du
        dot(A, x, out=ax)
        dot(B, u[n + 1], out=bu)
        add(ax, bu, out=x)
    return time.perf_counter() - t0, y, time.process_time() - c0


def _step_state_space_c(phases, u) -> tuple[float, np.ndarray]:
    """As :func:`_step_state_space`, in the C loop of orchestrator/kernel/statespace.c."""
    import ctypes

    from orchestrator.kernel.build import load_library

    lib = load_library(Path(__file__).with_name("kernel") / "statespace.c")
    fn = lib.rc_state_space_run
    fn.argtypes = [ctypes.c_int64] * 4 + [ctypes.c_void_p] * 4 + [ctypes.c_int64] + [ctypes.c_void_p] * 4
    fn.restype = None
    n_steps = len(u) - 1
    nx, nu, ny = phases[0][0].shape[0], phases[0][1].shape[1], phases[0][2].shape[0]
    stacked = [np.ascontiguousarray(np.stack([ph[i] for ph in phases])) for i in range(4)]
    x, work = np.full(nx, 1e-6), np.empty(nx)
    y = np.empty((n_steps, ny))
    uu = np.ascontiguousarray(u[1:])
    ptr = [a.ctypes.data for a in stacked]
    c0, t0 = time.process_time(), time.perf_counter()
    fn(nx, nu, ny, len(phases), *ptr, n_steps, x.ctypes.data, uu.ctypes.data, y.ctypes.data, work.ctypes.data)
    return time.perf_counter() - t0, y, time.process_time() - c0


# ------------------------------------------------------------------------------------------- libcosim
def flat_system(system):
    """``system`` without the connections from system inputs (libcosim cannot drive them; zero inputs)."""
    links = tuple(ln for ln in system.links if ln.start_element is not None)
    return dataclasses.replace(system, links=links)


def _observed(system) -> list[tuple[str, str, int, float, float]]:
    """(output, component, value reference, factor, offset) of each system output's source."""
    out = []
    for ln in system.links:
        if ln.end_element is None and ln.start_element is not None:
            vr = system.descriptions[ln.start_element].variables[ln.start_connector].vr
            out.append((ln.end_connector, ln.start_element, vr, ln.factor, ln.offset))
    return out


def time_libcosim(system, *, n_steps: int, step_size: float, repeat: int = 3, timeout: float = 900.0) -> dict:
    """Best-of-``repeat`` wall time of libcosim's ``execution.step(n_steps)`` on the flattened system.

    Runs in a subprocess (``python -m orchestrator.bench``); loading the SSP is not timed.

    Returns
    -------
    dict
        ``wall_time_s`` (best) [s], ``runs_s`` [s], ``final`` system outputs after the last run.

    Raises
    ------
    FmuError
        libcosim could not load or step the system, or its process crashed before reporting.
    """
    from orchestrator.libcosim import export_flat, step_size_ns

    flat = flat_system(system)
    probes = _observed(flat)
    with tempfile.TemporaryDirectory(prefix="rotorcosim-bench-") as tmp:
        export_flat(flat, tmp)
        cmd = [
            sys.executable,
            "-m",
            "orchestrator.bench",
            tmp,
            "--steps",
            str(n_steps),
            "--step-ns",
            str(step_size_ns(step_size)),
            "--repeat",
            str(repeat),
            "--probes",
            json.dumps([[p[1], p[2]] for p in probes]),
        ]
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if not lines:
        last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        how = f"signal {-proc.returncode}" if proc.returncode < 0 else f"exit code {proc.returncode}"
        raise FmuError(f"libcosim benchmark run failed ({how}): {last}")
    report = json.loads(lines[-1])
    if "error" in report:
        raise FmuError(f"libcosim benchmark run failed: {report['error']}")
    final = {name: v * f + o for (name, _, _, f, o), v in zip(probes, report["final"], strict=True)}
    return {"wall_time_s": min(report["runs_s"]), "runs_s": report["runs_s"], "final": final,
            "cpu_time_s": min(report.get("cpu_runs_s") or [float("nan")])}


def _libcosim_worker(directory: str, *, n_steps: int, step_ns: int, repeat: int, probes) -> dict:
    """Load the exported system ``repeat`` times and time ``execution.step(n_steps)`` each time."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    runs, cpus, keep, final = [], [], [], []
    for _ in range(repeat):
        try:
            execution = CosimExecution.from_ssp_file(directory, step_size=step_ns)
        except AssertionError as exc:
            return {"error": f"libcosim could not load {directory}: {exc}"}
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        # Executions are kept alive: freeing pythonfmu instances can corrupt the heap (docs/master.md).
        keep.append((execution, observer))
        c0, t0 = time.process_time(), time.perf_counter()
        ok = execution.step(n_steps)
        runs.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        if not ok:
            return {"error": f"execution.step({n_steps}) failed"}
        index = {(i.name.decode() if isinstance(i.name, bytes) else i.name): i.index for i in execution.slave_infos()}
        final = [float(observer.last_real_values(index[comp], [vr])[0]) for comp, vr in probes]
    return {"runs_s": runs, "cpu_runs_s": cpus, "final": final}


def main(argv=None) -> int:
    """Subprocess entry: ``python -m orchestrator.bench DIR --steps N --step-ns H --repeat R --probes J``."""
    p = argparse.ArgumentParser(prog="python -m orchestrator.bench")
    p.add_argument("directory")
    p.add_argument("--steps", type=int, required=True)
    p.add_argument("--step-ns", type=int, required=True)
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--probes", default="[]")
    a = p.parse_args(argv)
    report = _libcosim_worker(
        a.directory,
        n_steps=a.steps,
        step_ns=a.step_ns,
        repeat=a.repeat,
        probes=[tuple(x) for x in json.loads(a.probes)],
    )
    print(json.dumps(report), flush=True)
    return 0


# ---------------------------------------------------------------------------------------------- native
def fmu_variant(system) -> str:
    """``"native"`` if every FMU of ``system`` is a native (C) FMU of the project, ``"pythonfmu"`` if none
    is, else ``"mixed"`` (from each modelDescription's generationTool)."""
    native = [d.generation_tool.startswith("rotorcosim native") for d in system.descriptions.values()]
    return "native" if native and all(native) else "mixed" if any(native) else "pythonfmu"


def native_variant(path, work_dir) -> Path:
    """A copy of the example at ``path`` whose FMUs are rebuilt natively where fmus/native has the kind.

    The example directory (``path`` itself, or the folder of an ``.ssd``) is copied into
    ``work_dir/examples/<name>`` without its FMUs; every FMU it references under ``resources/`` is built as
    a native FMU if its name is a native kind (``fmus/native/kinds.py``) or a rotor ``<name>_rotor`` with
    a ``rotor.toml`` beside the SSD, and copied from the original otherwise.

    Returns
    -------
    Path
        The copied system (same file name as ``path``).

    Raises
    ------
    FmuError
        ``path`` is not an example directory of this layout (an ``.ssp`` archive, FMUs elsewhere), or a
        native build failed.
    """
    import shutil

    from fmus.build import build_any
    from fmus.native.kinds import KINDS
    from orchestrator.examples import install_fmus, referenced_fmus

    path = Path(path).resolve()
    example = path if path.is_dir() else path.parent
    if path.suffix == ".ssp" or not any(example.glob("*.ssd")):
        raise FmuError(f"{path}: the native variant is built for a system directory with resources/*.fmu "
                       "(pass --native-system for another layout)")
    work_dir = Path(work_dir)
    build = work_dir / "fmus"
    build.mkdir(parents=True, exist_ok=True)
    for name in referenced_fmus(example):
        rotor = name.endswith("_rotor") and (example / "rotor.toml").exists()
        if rotor:
            continue  # install_fmus rebuilds it from rotor.toml
        try:
            if name in KINDS:
                build_any(name, build, native=True)
            elif (example / "resources" / f"{name}.fmu").exists():
                shutil.copy2(example / "resources" / f"{name}.fmu", build / f"{name}.fmu")
        except Exception as exc:  # noqa: BLE001 - any build failure: the native rows are reported unavailable
            raise FmuError(f"native build of {name!r} failed: {type(exc).__name__}: {exc}") from None
    target = work_dir / "examples" / example.name
    shutil.copytree(example, target, ignore=shutil.ignore_patterns("*.fmu"))
    try:
        install_fmus(build, target.parent, native=True)
    except Exception as exc:  # noqa: BLE001
        raise FmuError(f"native build of the rotor of {example.name!r} failed: {type(exc).__name__}: {exc}") from None
    return target if path.is_dir() else target / path.name


def _row(fmus, master, algorithm, step_size, n_steps, wall, cpu, **extra) -> dict:
    return {"fmus": fmus, "master": master, "algorithm": algorithm, "step_size": step_size, "steps": n_steps,
            "wall_time_s": wall, "us_per_step": 1e6 * wall / n_steps,
            "real_time_factor": n_steps * step_size / wall, "cpu_time_s": cpu,
            "cpu_us_per_step": 1e6 * cpu / n_steps, **extra}


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a.view(np.uint64), b.view(np.uint64)))


def _step_figures(systems: dict, *, step_size, stop_time, algorithm, repeat, libcosim) -> dict:
    """Every loop at one communication step: rows, ratios and the kernel's bit-for-bit check."""
    from orchestrator.master import n_steps_for

    n = n_steps_for(0.0, stop_time, step_size)
    kw = dict(n_steps=n, step_size=step_size, repeat=repeat)
    rows, times, cpus, bit_equal = [], {}, {}, {}
    for label, system in systems.items():
        runs = {}
        for kernel in (False, True):
            try:
                r = time_master(system, algorithm=algorithm, kernel=kernel, **kw)
            except FmuError as exc:  # kernel=True where it cannot run: say so, keep the Python figure
                rows.append({"fmus": label, "master": "kernel", "step_size": step_size, "unavailable": str(exc)})
                continue
            runs[kernel] = r
            master = "kernel" if kernel else "python"
            times[(label, master)], cpus[(label, master)] = r["wall_time_s"], r["cpu_time_s"]
            rows.append(_row(label, master, algorithm, step_size, n, r["wall_time_s"], r["cpu_time_s"],
                             final=r["final"]))
        if len(runs) == 2:
            bit_equal[label] = _same_bits(runs[False]["outputs"], runs[True]["outputs"])
    native = systems.get("native")
    if native is not None and libcosim:
        try:
            lib = _libcosim_figures(native, n_steps=n, step_size=step_size, repeat=repeat)
            rows.append(_row("native", "libcosim", "jacobi", step_size, n, lib["wall_time_s"], lib["cpu_time_s"],
                             final_relative_deviation=lib["final_relative_deviation"]))
            rows.append(_row("native", "kernel", "jacobi", step_size, n, lib["ours_jacobi_wall_time_s"],
                             lib["ours_jacobi_cpu_time_s"]))
            times[("native", "libcosim")], cpus[("native", "libcosim")] = lib["wall_time_s"], lib["cpu_time_s"]
            times[("native", "kernel jacobi")] = lib["ours_jacobi_wall_time_s"]
            cpus[("native", "kernel jacobi")] = lib["ours_jacobi_cpu_time_s"]
        except (WiringError, FmuError) as exc:
            rows.append({"fmus": "native", "master": "libcosim", "step_size": step_size, "unavailable": str(exc)})
    any_system = native if native is not None else next(iter(systems.values()))
    try:
        mono = time_monolithic(any_system, algorithm=algorithm, **kw)
        rows.append(_row("linear model", "monolithic numpy", algorithm, step_size, n, mono["wall_time_s"],
                         mono["cpu_time_s"], states=mono["states"], phases=mono["phases"]))
        times["monolithic numpy"], cpus["monolithic numpy"] = mono["wall_time_s"], mono["cpu_time_s"]
        if mono["compiled_wall_time_s"] is not None:
            rows.append(_row("linear model", "monolithic C", algorithm, step_size, n, mono["compiled_wall_time_s"],
                             mono["compiled_cpu_time_s"], states=mono["states"], phases=mono["phases"],
                             max_deviation_from_numpy=mono["compiled_max_deviation"]))
            times["monolithic C"], cpus["monolithic C"] = mono["compiled_wall_time_s"], mono["compiled_cpu_time_s"]
    except Exception as exc:  # noqa: BLE001 - no analytic model of this system: no monolithic limit
        rows.append({"fmus": "linear model", "master": "monolithic", "step_size": step_size,
                     "unavailable": f"{type(exc).__name__}: {exc}"})

    def ratios_of(times):
        def ratio(a, b):
            return times[a] / times[b] if a in times and b in times and times[b] > 0 else None

        return {
            "kernel_speedup_pythonfmu": ratio(("pythonfmu", "python"), ("pythonfmu", "kernel")),
            "kernel_speedup_native": ratio(("native", "python"), ("native", "kernel")),
            "native_over_pythonfmu_speedup": ratio(("pythonfmu", "python"), ("native", "kernel")),
            "native_libcosim_ratio": ratio(("native", "libcosim"), ("native", "kernel jacobi")),
            "native_monolithic_ratio": ratio(("native", "kernel"), "monolithic C"),
            "native_monolithic_numpy_ratio": ratio(("native", "kernel"), "monolithic numpy"),
            "native_real_time_factor": (n * step_size / times[("native", "kernel")]
                                        if ("native", "kernel") in times else None),
        }

    return {"step_size": step_size, "steps": n, "rows": rows, "ratios": ratios_of(times),
            "ratios_cpu": ratios_of(cpus), "kernel_bit_equal": bit_equal}


def _native_goals(first: dict, which: str = "ratios") -> tuple[dict, dict]:
    goals, met = {}, {}
    for key, (value, kind) in NATIVE_GOALS.items():
        goals[key] = {"min": value} if kind == "min" else {"max": value}
        got = first[which].get(key)
        met[key] = None if got is None else (got >= value if kind == "min" else got <= value)
    return goals, met


# ------------------------------------------------------------------------------------------- together
def bench_system(
    path,
    *,
    stop_time: float = 2.0,
    step_size: float = 2e-4,
    repeat: int = 3,
    parameter_set: str | None = "levitation",
    algorithm: str | None = None,
    libcosim: bool = True,
    profile: bool = True,
    step_sizes=None,
    native: bool = True,
    native_system=None,
) -> dict:
    """Every figure of ``rotorcosim bench`` for one system (see the module docstring).

    Parameters
    ----------
    path : path-like
        System (as for :func:`orchestrator.master.load_system`); its FMUs must be installed.
    stop_time, step_size : float
        Simulated time and communication step [s], from t = 0.
    repeat : int
        Runs per timing; the best is reported.
    parameter_set : str or None
        Parameter set applied (default ``"levitation"``: the HMBTR rotor starts 0.1 mm off centre).
    algorithm : {"jacobi", "gauss_seidel"}, optional
        Our coupling scheme (default: the system's declared one, else Jacobi).
    libcosim, profile : bool
        Also time libcosim / the per-component profile.
    step_sizes : sequence of float, optional
        Communication steps of the loop table (``steps_table``) [s]; default ``(step_size,)``. The native
        goals are judged at the first one.
    native : bool
        Build the native variant of the system (:func:`native_variant`) for the loop table.
    native_system : path-like, optional
        A native variant built elsewhere (instead of building one).

    Returns
    -------
    dict
        Figures, as documented in docs/PERFORMANCE.md.
    """
    from orchestrator.master import load_system, n_steps_for

    check_fmus_installed(path)
    n_steps = n_steps_for(0.0, stop_time, step_size)
    system = load_system(path, parameter_set=parameter_set)
    try:
        algorithm = (algorithm or system.structure.algorithm or "jacobi").replace("-", "_")
        kw = dict(n_steps=n_steps, step_size=step_size)
        ours = time_master(system, algorithm=algorithm, repeat=repeat, **kw)
        out = _loop_figures(ours, n_steps, step_size)
        out.update(
            system=str(system.structure.file),
            parameter_set=parameter_set,
            algorithm=algorithm,
            stop_time=stop_time,
            step_size=step_size,
            steps=n_steps,
            repeat=repeat,
            final=ours["final"],
            runs_s=ours["runs_s"],
        )
        out["component_do_step_us"] = {k: 1e6 * v / n_steps for k, v in ours["do_step_s"].items()}
        out.update(_monolithic_figures(system, ours, algorithm=algorithm, repeat=repeat, **kw))
        if profile:
            out["profile"] = _profile_figures(system, out, algorithm=algorithm, **kw)
        if libcosim:
            out.update(_libcosim_all(path, system, ours, parameter_set=parameter_set, repeat=repeat, **kw))
        out.update(_native_table(path, system, parameter_set=parameter_set, algorithm=algorithm, repeat=repeat,
                                 stop_time=stop_time, step_sizes=tuple(step_sizes or (step_size,)),
                                 libcosim=libcosim, native=native, native_system=native_system))
    finally:
        system.close()
    out["goals"] = dict(GOALS)
    out["goals_met"] = {k: (out[k] >= v if out.get(k) is not None else None) for k, v in GOALS.items()}
    out["machine"] = machine_info()
    out["summary"] = summary(out)
    return out


def _native_table(path, system, *, parameter_set, algorithm, repeat, stop_time, step_sizes, libcosim, native,
                  native_system) -> dict:
    """``steps_table`` (one :func:`_step_figures` per step), ``native`` (where the native variant came
    from, or why it is unavailable) and the native goals."""
    from orchestrator.master import load_system

    out = {"native": {}}
    systems = {fmu_variant(system): system}
    with tempfile.TemporaryDirectory(prefix="rotorcosim-bench-native-") as tmp:
        native_sys = None
        if "native" not in systems and (native or native_system is not None):
            try:
                where = Path(native_system) if native_system is not None else native_variant(path, tmp)
                native_sys = load_system(where, parameter_set=parameter_set)
                if fmu_variant(native_sys) == "pythonfmu":
                    raise FmuError(f"{where}: none of its FMUs is native (fmus/native has no kind for "
                                   f"{', '.join(native_sys.components)})")
                systems["native"] = native_sys
                out["native"] = {"system": str(where), "variant": fmu_variant(native_sys),
                                 "built": native_system is None}
            except RotorcosimError as exc:  # no native kinds, a failed build, a system it cannot load
                out["native"] = {"unavailable": str(exc)}
        try:
            out["steps_table"] = [
                _step_figures(systems, step_size=h, stop_time=stop_time, algorithm=algorithm, repeat=repeat,
                              libcosim=libcosim)
                for h in step_sizes
            ]
        finally:
            if native_sys is not None:
                native_sys.close()
    out["native_goals"], out["native_goals_met"] = _native_goals(out["steps_table"][0])
    out["native_goals_met_cpu"] = _native_goals(out["steps_table"][0], "ratios_cpu")[1]
    return out


def _loop_figures(run: dict, n_steps: int, step_size: float) -> dict:
    wall = run["wall_time_s"]
    return {"wall_time_s": wall, "real_time_factor": n_steps * step_size / wall, "us_per_step": 1e6 * wall / n_steps}


def _profile_figures(system, out, *, n_steps, step_size, algorithm) -> dict:
    # A shorter run is enough for per-step means and keeps the bench short.
    prof = profile_master(system, n_steps=min(n_steps, 5000), step_size=step_size, algorithm=algorithm)
    fmu_us = sum(sum(c.values()) for c in prof["components"].values())
    # The per-phase sum carries 4 timer calls per component; master_overhead_us_per_step (Master.run
    # against a bare loop over the same calls, no timers) is the cleaner figure for the master's share.
    prof["fmu_calls_us_per_step"] = fmu_us
    return prof


def _monolithic_figures(system, ours, *, algorithm, repeat, n_steps, step_size) -> dict:
    try:
        mono = time_monolithic(system, algorithm=algorithm, repeat=repeat, n_steps=n_steps, step_size=step_size)
    except WiringError as exc:  # a component without a linear model: no monolithic limit to compare with
        return {"monolithic": {"unavailable": str(exc)}, "monolithic_ratio": None}
    except Exception as exc:  # noqa: BLE001 - FMPy's validating reader raises its own errors for foreign FMUs
        return {
            "monolithic": {"unavailable": f"no analytic model: {type(exc).__name__}: {exc}"},
            "monolithic_ratio": None,
        }
    return {
        "monolithic": {**mono, "us_per_step": 1e6 * mono["wall_time_s"] / n_steps},
        "monolithic_ratio": ours["wall_time_s"] / mono["wall_time_s"],
    }


def _libcosim_all(path, system, ours, *, parameter_set, repeat, n_steps, step_size) -> dict:
    """libcosim on the run itself and, with a parameter set, on the SSD's own values; errors are reported."""
    from orchestrator.master import load_system

    kw = dict(n_steps=n_steps, step_size=step_size)
    try:
        lib = _libcosim_figures(system, repeat=repeat, **kw)
    except (WiringError, FmuError) as exc:  # not exportable, libcosim missing or crashed: say so
        return {"libcosim": {"unavailable": str(exc)}, "libcosim_ratio": None}
    out = {
        "libcosim": lib,
        "libcosim_ratio": lib["wall_time_s"] / lib["ours_jacobi_wall_time_s"],
        "libcosim_ratio_vs_declared": lib["wall_time_s"] / ours["wall_time_s"],
    }
    if parameter_set is not None:
        # The same comparison on the SSD's own values (HMBTR: rotor at rest at the centre, no current
        # saturation): the FMU work is smallest, so this shows the coupling overhead.
        with load_system(path) as nominal:
            nom = _libcosim_figures(nominal, repeat=1, **kw)
        out["libcosim_nominal"] = nom
        out["libcosim_ratio_nominal"] = nom["wall_time_s"] / nom["ours_jacobi_wall_time_s"]
    return out


def _libcosim_figures(system, *, n_steps, step_size, repeat) -> dict:
    lib = time_libcosim(system, n_steps=n_steps, step_size=step_size, repeat=repeat)
    jac = time_master(flat_system(system), n_steps=n_steps, step_size=step_size, algorithm="jacobi", repeat=repeat)
    # Same scheme and trajectory: the final outputs agree to rounding (an unstable run amplifies it).
    dev = max((abs(lib["final"][k] - v) / max(abs(v), 1e-300) for k, v in jac["final"].items()), default=0.0)
    return {
        "wall_time_s": lib["wall_time_s"],
        "us_per_step": 1e6 * lib["wall_time_s"] / n_steps,
        "runs_s": lib["runs_s"],
        "final": lib["final"],
        "ours_jacobi_wall_time_s": jac["wall_time_s"],
        "cpu_time_s": lib["cpu_time_s"],
        "ours_jacobi_cpu_time_s": jac["cpu_time_s"],
        "ours_jacobi_us_per_step": 1e6 * jac["wall_time_s"] / n_steps,
        "ours_jacobi_do_step_us": {k: 1e6 * v / n_steps for k, v in jac["do_step_s"].items()},
        "ours_jacobi_final": jac["final"],
        "final_relative_deviation": dev,
    }


def summary(out: dict) -> str:
    """Human-readable lines of a :func:`bench_system` result."""
    lines = [
        f"{out['system']} ({out['parameter_set']}), {out['steps']} steps of {out['step_size']:g} s, "
        f"{out['algorithm']}, best of {out['repeat']}:",
        f"  ours: {out['us_per_step']:.1f} us/step, real-time factor {out['real_time_factor']:.2f} "
        f"(goal >= {GOALS['real_time_factor']:g})",
        "  doStep per component [us/step]: "
        + ", ".join(f"{k} {v:.1f}" for k, v in out["component_do_step_us"].items()),
    ]
    mono = out["monolithic"]
    lines.append(
        f"  monolithic: unavailable ({mono['unavailable']})"
        if "unavailable" in mono
        else f"  monolithic state space ({mono['states']} states): {mono['us_per_step']:.2f} us/step; "
        f"ours / monolithic = {out['monolithic_ratio']:.0f}"
    )
    prof = out.get("profile")
    if prof and prof["components"]:
        parts = ", ".join(
            f"{k} set {c['set_us']:.1f} + doStep {c['do_step_us']:.1f} + get {c['get_us']:.1f}"
            for k, c in prof["components"].items()
        )
        lines.append(f"  profile [us/step]: {parts}")
        lines.append(
            f"  master overhead: Master.run {prof['run_us_per_step']:.1f} - bare calls "
            f"{prof['bare_calls_us_per_step']:.1f} = {prof['master_overhead_us_per_step']:.1f} us/step"
        )
    lib = out.get("libcosim")
    if lib and "unavailable" in lib:
        lines.append(f"  libcosim: unavailable ({lib['unavailable']})")
    elif lib:
        lines.append(
            f"  libcosim (jacobi-like): {lib['us_per_step']:.1f} us/step vs ours jacobi "
            f"{lib['ours_jacobi_us_per_step']:.1f}: libcosim / ours = {out['libcosim_ratio']:.2f} "
            f"(goal >= {GOALS['libcosim_ratio']:g}); vs ours {out['algorithm']}: "
            f"{out['libcosim_ratio_vs_declared']:.2f}"
        )
    nom = out.get("libcosim_nominal")
    if nom:
        lines.append(
            f"  libcosim on the SSD's own parameters (no parameter set): {nom['us_per_step']:.1f} us/step vs "
            f"ours jacobi {nom['ours_jacobi_us_per_step']:.1f}: libcosim / ours = "
            f"{out['libcosim_ratio_nominal']:.2f}"
        )
    lines += _table_summary(out)
    m = out["machine"]
    load = "?" if m["load_average_1min"] is None else f"{m['load_average_1min']:.2f}"
    lines.append(f"  machine: {m['cpus']} CPUs, load {load}, {m['date_utc']} UTC")
    return "\n".join(lines)


def _table_summary(out: dict) -> list[str]:
    lines = []
    nat = out.get("native", {})
    if "unavailable" in nat:
        lines.append(f"  native FMUs: unavailable ({nat['unavailable']})")
    for step in out.get("steps_table", ()):
        lines.append(f"  at {1e6 * step['step_size']:g} us ({step['steps']} steps) "
                     "[wall us/step, real-time factor, CPU us/step]:")
        for r in step["rows"]:
            what = f"{r['fmus']} / {r['master']}" + (f" ({r['algorithm']})" if "algorithm" in r else "")
            lines.append(f"    {what:<42} " + (f"unavailable: {r['unavailable']}" if "unavailable" in r
                                                else f"{r['us_per_step']:9.2f} {r['real_time_factor']:9.1f} "
                                                f"{r['cpu_us_per_step']:9.2f}"))
        for key, name in (("ratios", "ratios (wall)"), ("ratios_cpu", "ratios (CPU)")):
            ratios = ", ".join(f"{k} {v:.3g}" for k, v in step.get(key, {}).items() if v is not None)
            lines.append(f"    {name}: {ratios}")
        if step["kernel_bit_equal"]:
            lines.append("    kernel == Python master bit for bit: "
                         + ", ".join(f"{k} {v}" for k, v in step["kernel_bit_equal"].items()))
    met = out.get("native_goals_met")
    if met:
        lines.append("  native goals at the first step: " + ", ".join(
            f"{k} {out['steps_table'][0]['ratios'][k]:.3g} "
            f"({'>=' if 'min' in out['native_goals'][k] else '<='} "
            f"{next(iter(out['native_goals'][k].values())):g}: {'met' if v else 'NOT met'})"
            for k, v in met.items() if v is not None))
    return lines


if __name__ == "__main__":
    # Skip interpreter teardown: pythonfmu FMUs with OpenBLAS threads can abort at exit (docs/master.md),
    # after the figures are printed.
    code = main()
    sys.stdout.flush()
    os._exit(code)
