"""The compiled stepping kernel (orchestrator/kernel) against the Python path of the master, bit for bit.

Each test runs the same system twice, ``Master(kernel=False)`` (the Python loop of ``Master.step``) and
``Master(kernel=True)`` (kernel.c), and compares the recorded values as bit patterns: the kernel must make
the same FMI calls with the same arguments and round every ``value * factor + offset`` exactly as numpy
does. The systems use a step (1 ms), gains and transformations that are not exact in binary, so a
reordered or fused operation would show in the last bit. Failures (fmi2Error, fmi2Discard, NaN) must stop
at the same step with the same message.
"""

from __future__ import annotations

import numpy as np
import pytest
from _ssp_helpers import GAIN_IO, component, connection, connector, write_ssd
from numpy.testing import assert_array_equal

import orchestrator.master as master_module
from orchestrator.errors import FmuDiscard, FmuStepError
from orchestrator.kernel import KernelUnavailable
from orchestrator.master import Master, load_system, simulate

H = 1e-3
UNITS = ('<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
         '<ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>')


def _bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _mixed(tmp_path, fmus, *, multiple=3):
    """Two chains and a system input.

    ramp (slope 0.37) --[factor 0.3, offset -0.7]--> g (k 1.7, every ``multiple`` steps) --> acc -> out [mm]
    system input u [mm] --(unit conversion 1e-3)--> g_in (k 2.1) --> acc2 -> out2 [m]
    """
    return write_ssd(tmp_path / "mixed", [
        component("src", fmus["Ramp"], [connector("y", "output")], parameters={"slope": 0.37}),
        component("g", fmus["Gain"], GAIN_IO, parameters={"k": 1.7}, multiple=multiple),
        component("acc", fmus["Accumulator"], GAIN_IO),
        component("g_in", fmus["Gain"], GAIN_IO, parameters={"k": 2.1}),
        component("acc2", fmus["Accumulator"], GAIN_IO),
    ], [connection("src.y", "g.u", factor=0.3, offset=-0.7), connection("g.y", "acc.u"),
        connection("acc.y", "out"), connection("u", "g_in.u"), connection("g_in.y", "acc2.u"),
        connection("acc2.y", "out2")],
        system_connectors=[connector("u", "input", unit="mm"), connector("out", "output", unit="mm"),
                           connector("out2", "output", unit="m")], units=UNITS)


def _run(system, *, kernel, algorithm, n_steps, inputs=None, record=None, modes=("run", "step", "advance"),
         step=H):
    """[outputs of Master.run, record rows of Master.step + Master.sample, record rows of Master.advance in
    stretches of 7 steps] (the ``modes`` asked for)."""
    out = []
    for how in modes:
        with Master(system, step_size=step, algorithm=algorithm, kernel=kernel, record=record) as master:
            if inputs is not None:
                master.set_system_inputs(inputs[0])
            master.initialize(0.0)
            assert (master._kernel is not None) is kernel
            if how == "run":
                out.append(master.run(n_steps, inputs=inputs))
            elif how == "advance":
                rows = np.empty((n_steps + 1, len(master.record_names)))
                master.sample(rows[0])
                for j in range(1, n_steps + 1, 7):
                    k = min(7, n_steps + 1 - j)
                    master.advance(k, inputs=None if inputs is None else inputs[j:j + k], record=rows[j:j + k])
                out.append(rows)
            else:
                rows = np.empty((n_steps + 1, len(master.record_names)))
                master.sample(rows[0])
                for n in range(1, n_steps + 1):
                    master.step(None if inputs is None else inputs[n])
                    master.sample(rows[n])
                out.append(rows)
            assert master.n == n_steps
    return out


@pytest.mark.parametrize("small_port", [8, 0], ids=["element-wise", "numpy-ports"])
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_kernel_equals_python_path_bit_for_bit_with_transforms_units_multirate_and_inputs(
        tmp_path, fmus, algorithm, small_port, monkeypatch):
    # small_port 0: every port takes the Python path's numpy branch (take/put, transform only when the
    # connection is not the identity), as ports of more than SMALL_PORT values do.
    monkeypatch.setattr(master_module, "SMALL_PORT", small_port)
    system = load_system(_mixed(tmp_path, fmus))
    n = 200
    t = np.arange(n + 1) * H
    u = np.sin(37.0 * t + 0.1)[:, None] * 3.3  # [mm]
    record = ["out", "out2", "g.u", "g.y", "g_in.u", "acc.y", "u"]
    py = _run(system, kernel=False, algorithm=algorithm, n_steps=n, inputs=u, record=record)
    c = _run(system, kernel=True, algorithm=algorithm, n_steps=n, inputs=u, record=record)
    for a, b in zip(py, c, strict=True):
        assert_array_equal(_bits(a), _bits(b))
    rows = c[1]
    # The run is not trivial: the transform, the multi-rate hold and the unit conversion all act.
    assert abs(rows[-1, 0]) > 1.0 and abs(rows[-1, 1]) > 1e-4
    g_y = rows[:, record.index("g.y")]
    assert 0 < np.count_nonzero(np.diff(g_y[1:])) < 0.5 * n  # held between the multi-rate steps
    assert rows[5, record.index("g_in.u")] != 0.0


def test_hmbtr_loop_equals_python_path_bit_for_bit(built_examples):
    system = load_system(built_examples / "hmbtr", parameter_set="levitation")
    try:
        for algorithm in ("gauss_seidel", "jacobi"):
            # the SSD's declared step Ts/4 (a step that does not divide Ts is refused)
            py = _run(system, kernel=False, algorithm=algorithm, n_steps=400, modes=("run",), step=5e-5)
            c = _run(system, kernel=True, algorithm=algorithm, n_steps=400, modes=("run",), step=5e-5)
            for a, b in zip(py, c, strict=True):
                assert_array_equal(_bits(a), _bits(b))
            assert np.ptp(c[0], axis=0).min() > 0  # the levitation transient moves every output
    finally:
        system.close()


def test_simulate_through_the_kernel_equals_the_python_path(tmp_path, fmus, monkeypatch):
    system = load_system(_mixed(tmp_path, fmus, multiple=2))
    runs = []
    for env in ("0", "1"):
        monkeypatch.setenv("ROTORCOSIM_KERNEL", env)
        runs.append(simulate(system, stop_time=0.1, step_size=H, algorithm="gauss_seidel",
                             inputs={"u": lambda t: np.cos(11.0 * t)}, record=["out", "out2", "g.y"]))
    assert_array_equal(_bits(runs[0].values), _bits(runs[1].values))
    assert np.all(runs[1].values[-1] != 0.0)


def _failing(tmp_path, fmus, *, nan=False):
    kind = "NanSource" if nan else "Failing"
    return write_ssd(tmp_path / kind, [
        component("src", fmus["Ramp"], [connector("y", "output")]),
        component("bad", fmus[kind], [connector("y", "output")]),
        component("g", fmus["Gain"], GAIN_IO),
    ], [connection("src.y", "g.u"), connection("bad.y", "y"), connection("g.y", "y2")],
        system_connectors=[connector("y", "output"), connector("y2", "output")])


def _failure(system, *, kernel, algorithm, exc):
    with Master(system, step_size=0.125, algorithm=algorithm, kernel=kernel) as master:
        master.initialize(0.0)
        with pytest.raises(exc) as info:
            master.run(8)
        return str(info.value), master.n


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_nan_stops_at_the_same_step_naming_component_and_connector(tmp_path, fmus, algorithm):
    system = load_system(_failing(tmp_path, fmus, nan=True))
    py = _failure(system, kernel=False, algorithm=algorithm, exc=FmuStepError)
    c = _failure(system, kernel=True, algorithm=algorithm, exc=FmuStepError)
    assert c == py
    message, n = c
    # NanSource turns NaN from t = 0.5 s: the step from 0.375 s ends at 0.5 s and is not counted.
    assert n == 3
    assert "component 'bad', connector 'y' is nan at t=0.5 s (after the step from t=0.375 s)" in message


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_fmu_error_status_stops_naming_the_component_function_and_time(tmp_path, fmus, algorithm):
    system = load_system(_failing(tmp_path, fmus))
    py = _failure(system, kernel=False, algorithm=algorithm, exc=FmuStepError)
    c = _failure(system, kernel=True, algorithm=algorithm, exc=FmuStepError)
    assert c == py
    message, n = c
    assert n == 4
    assert message.startswith("component 'bad': fmi2DoStep returned fmi2") and "at t=0.5 s" in message


def test_fmu_discard_raises_fmu_discard_at_the_same_step(tmp_path, fmus):
    system = load_system(_failing(tmp_path, fmus), overrides={"bad.discard": "true"})
    py = _failure(system, kernel=False, algorithm="gauss_seidel", exc=FmuDiscard)
    c = _failure(system, kernel=True, algorithm="gauss_seidel", exc=FmuDiscard)
    assert c == py and c[1] == 4 and "fmi2Discard" in c[0]


def test_kernel_leaves_the_breadcrumb_and_timers_of_the_python_path(tmp_path, fmus):
    system = load_system(_mixed(tmp_path, fmus, multiple=1))
    crumbs, timers = [], []
    for kernel in (False, True):
        with Master(system, step_size=H, algorithm="gauss_seidel", kernel=kernel) as master:
            master.initialize(0.0)
            master.run(7)
            crumbs.append(tuple(master.crumb[1:3]))
            timers.append(master.timing())
    assert crumbs[0] == crumbs[1] == (3.0 * 4 + 2, 6 * H)  # the get of the last component, step from t_6
    assert set(timers[1]) == set(timers[0]) and all(v > 0 for v in timers[1].values())


def test_opt_out_and_fallbacks(tmp_path, fmus, monkeypatch):
    import orchestrator.kernel.plan as plan

    system = load_system(_mixed(tmp_path, fmus))

    def kernel_of(**kw):
        with Master(system, step_size=H, **kw) as master:
            master.initialize(0.0)
            return master._kernel

    assert kernel_of() is not None
    assert kernel_of(kernel=False) is None
    monkeypatch.setenv("ROTORCOSIM_KERNEL", "0")
    assert kernel_of() is None
    assert kernel_of(kernel=True) is not None  # an explicit request wins over the environment
    monkeypatch.delenv("ROTORCOSIM_KERNEL")

    class Traced(Master):  # per-step Python work in the push: the kernel would bypass it
        def _push(self, entry, t):
            super()._push(entry, t)

    with Traced(system, step_size=H) as master:
        master.initialize(0.0)
        assert master._kernel is None

    def unavailable():
        raise KernelUnavailable("no Zig toolchain here")

    monkeypatch.setattr(plan, "load_library", unavailable)
    with pytest.raises(FmuStepError, match="kernel cannot run this system: no Zig toolchain here"):
        kernel_of(kernel=True)
    with pytest.warns(RuntimeWarning, match="using the Python master: no Zig toolchain here"):
        assert kernel_of() is None


@pytest.fixture(scope="module")
def hmbtr_native(built_examples, tmp_path_factory):
    from orchestrator.bench import fmu_variant, native_variant

    path = native_variant(built_examples / "hmbtr", tmp_path_factory.mktemp("native"))
    system = load_system(path, parameter_set="levitation")
    assert fmu_variant(system) == "native"
    yield system
    system.close()


@pytest.mark.parametrize(("algorithm", "step"), [("gauss_seidel", 5e-5), ("jacobi", 2e-4)])
def test_native_hmbtr_loop_equals_python_path_bit_for_bit(hmbtr_native, algorithm, step):
    py = _run(hmbtr_native, kernel=False, algorithm=algorithm, n_steps=400, step=step)
    c = _run(hmbtr_native, kernel=True, algorithm=algorithm, n_steps=400, step=step)
    for a, b in zip(py, c, strict=True):
        assert_array_equal(_bits(a), _bits(b))
    assert np.ptp(c[0], axis=0).min() > 0


def test_kernel_is_compiled_once_per_source_into_the_cache_and_errors_are_one_line(tmp_path, monkeypatch):
    from orchestrator.kernel import build

    cache = tmp_path / "cache"
    monkeypatch.setenv("ROTORCOSIM_KERNEL_CACHE", str(cache))
    monkeypatch.setattr(build, "_LOADED", {})
    src = tmp_path / "kernel.c"
    src.write_text(build.SOURCE.read_text())
    assert build.load_library(src).rc_kernel_version() == 1
    (first,) = cache.iterdir()
    stamp = first.stat().st_mtime_ns
    build._LOADED.clear()  # a new process: found in the cache, not compiled again
    build.load_library(src)
    assert list(cache.iterdir()) == [first] and first.stat().st_mtime_ns == stamp
    src.write_text(src.read_text() + "\n/* another source, another key */\n")
    build.load_library(src)
    assert len(list(cache.iterdir())) == 2
    src.write_text("int broken(void) { return }\n")
    with pytest.raises(KernelUnavailable, match=r"compiling kernel\.c failed: .*error") as info:
        build.load_library(src)
    assert "\n" not in str(info.value)
    assert len(list(cache.iterdir())) == 2  # no half-written library left behind


@pytest.mark.parametrize("target", ["x86_64-windows-gnu", "x86_64-macos", "aarch64-macos", "aarch64-linux-gnu"])
def test_kernel_sources_compile_warning_free_for_the_other_platforms(tmp_path, target):
    import subprocess
    import sys

    from orchestrator.kernel import build

    # Compile only (-c): a shared library for another platform would first build that platform's libc stubs
    # (minutes on a fresh machine); the sources' portability is what is checked here.
    flags = [f for f in build.FLAGS if f not in ("-shared", "-fPIC")]
    for source in (build.SOURCE, build.SOURCE.with_name("statespace.c")):
        out = tmp_path / f"{source.stem}-{target}.o"
        cmd = [sys.executable, "-m", "ziglang", "cc", "-target", target, "-c", *flags, "-o", str(out), str(source)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
        assert proc.returncode == 0, proc.stderr  # -Wall -Wextra -Werror: a warning fails
        assert out.stat().st_size > 1000


@pytest.fixture(scope="module")
def switch_fmu(tmp_path_factory):
    """The Integer/Boolean test FMU of tests/reliability (n_out = 2 n, on_out = not on, y = +-n)."""
    from pathlib import Path

    from pythonfmu import FmuBuilder

    script = Path(__file__).parents[1] / "reliability" / "fmu_sources" / "Switch.py"
    return Path(FmuBuilder.build_FMU(script, dest=tmp_path_factory.mktemp("switch")))


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_integer_and_boolean_connections_equal_the_python_path(tmp_path, switch_fmu, algorithm):
    io = [connector("n", "input", "Integer"), connector("on", "input", "Boolean"),
          connector("n_out", "output", "Integer"), connector("on_out", "output", "Boolean"),
          connector("y", "output")]
    path = write_ssd(tmp_path / "switch", [component("s1", switch_fmu, io), component("s2", switch_fmu, io)], [
        connection("n", "s1.n"), connection("on", "s1.on"), connection("s1.n_out", "s2.n"),
        connection("s1.on_out", "s2.on"), connection("s2.y", "y"), connection("s2.n_out", "n_out")],
        system_connectors=[connector("n", "input", "Integer"), connector("on", "input", "Boolean"),
                           connector("y", "output"), connector("n_out", "output", "Integer")])
    system = load_system(path)
    n = 24
    u = np.column_stack([np.arange(n + 1) % 7 - 3, np.arange(n + 1) % 3 == 0]).astype(float)
    record = ["y", "n_out", "s1.n_out", "s1.on_out"]
    py = _run(system, kernel=False, algorithm=algorithm, n_steps=n, inputs=u, record=record)
    c = _run(system, kernel=True, algorithm=algorithm, n_steps=n, inputs=u, record=record)
    for a, b in zip(py, c, strict=True):
        assert_array_equal(_bits(a), _bits(b))
    rows = c[1]
    # s1 steps with the system inputs of t_{n+1} (Gauss-Seidel) or t_n (Jacobi): n_out = 2 n after the step
    assert_array_equal(rows[1:, 2], 2 * u[1:, 0] if algorithm == "gauss_seidel" else 2 * u[:-1, 0])
    assert np.count_nonzero(rows[:, 0]) > n // 2 and set(np.unique(rows[:, 3])) <= {0.0, 1.0}
