"""What the crash breadcrumb costs the Python stepping loop: ``Master.step`` with its stores against the same
loop without them, in the same run.

Before each batch of FMI calls the master stores the component and call (``crumb[1]``) and once per step the
time (``crumb[2]``) into a ctypes array (:attr:`orchestrator.master.Master.crumb`), so that ``--isolate`` and
the sweep workers can name what died. The peer is :meth:`Master.step` itself with every breadcrumb line taken
out, built from its source at test time (so it cannot drift from the real loop); the test checks that the
stripped loop gives the same outputs bit for bit. Both run the HMBTR levitation loop (Gauss-Seidel, three
components, h = 50 us) on the pythonfmu FMUs and on their native variant (cheaper FMU calls, so the stores
weigh more), Python path (``kernel=False``: the compiled kernel's stores are plain C stores).

Short runs of the variants alternate (with a second master *with* the breadcrumb as a control: the spread
between the two identical masters is the noise floor of the figure) and the best of each counts. The
times are the CPU time of the stepping thread (``time.thread_time``, BLAS single-threaded as in
``simulate``): on a shared machine the wall time of a run mostly measures the other processes. An
independent estimate is printed next to it: the stores per step times the cost of one ctypes store (timeit).
"""

from __future__ import annotations

import ctypes
import inspect
import re
import textwrap
import time
import timeit
import types

import numpy as np
import pytest

from fmus.rotor._threads import single_thread_blas
from orchestrator import master as master_module
from orchestrator.master import Master, load_system, n_steps_for

STOP, STEP, ROUNDS = 0.02, 5e-5, 25  # 400 steps a run: a short run is less often preempted
_CRUMB_LINE = re.compile(r"^\s*crumb(\[\d\])? = ")


def _step_without_crumb():
    """``Master.step`` with the breadcrumb lines removed; (function, number of lines removed)."""
    source = textwrap.dedent(inspect.getsource(Master.step))
    kept = [line for line in source.splitlines() if not _CRUMB_LINE.match(line)]
    removed = len(source.splitlines()) - len(kept)
    assert "crumb" not in "\n".join(kept).split('"""')[-1], "a breadcrumb use the pattern does not catch"
    scope: dict = {}
    exec(compile("\n".join(kept), "<Master.step without breadcrumb>", "exec"), vars(master_module), scope)
    return scope["step"], removed


@pytest.fixture(scope="module", params=["pythonfmu", "native"])
def system(request, hmbtr, hmbtr_native):
    s = load_system(hmbtr if request.param == "pythonfmu" else hmbtr_native, parameter_set="levitation")
    yield request.param, s
    s.close()


def test_bench_crumb_overhead(benchmark, system):
    label, s = system
    n = n_steps_for(0.0, STOP, STEP)
    bare, removed = _step_without_crumb()
    assert removed == 8  # crumb = self.crumb, crumb[2] = t, three stores per component in each scheme's loop
    with Master(s, step_size=STEP, algorithm="gauss_seidel", kernel=False) as on, \
            Master(s, step_size=STEP, algorithm="gauss_seidel", kernel=False) as control, \
            Master(s, step_size=STEP, algorithm="gauss_seidel", kernel=False) as off:
        off.step = types.MethodType(bare, off)
        masters = {"on": on, "control": control, "off": off}

        def one(master):
            if master.n or master._initialized:
                master.reset()
            master.initialize(0.0, stop_time=STOP)
            t0 = time.thread_time()
            y = master.run(n)
            return time.thread_time() - t0, y

        walls = {key: [] for key in masters}
        outputs = {}
        blas = single_thread_blas()  # as simulate() runs: the FMUs' mat-vecs in this thread only
        blas.__enter__()
        for r in range(ROUNDS):  # alternate (and reverse every other round): a change of load hits all three
            for key in (list(masters) if r % 2 == 0 else list(masters)[::-1]):
                wall, outputs[key] = one(masters[key])
                walls[key].append(wall)
        blas.__exit__(None, None, None)
        assert np.array_equal(outputs["on"].view(np.uint64), outputs["off"].view(np.uint64))
        assert on.crumb[1] >= 0 and off.crumb[2] != off.crumb[2]  # stores happened in one, not in the other

        def setup():
            on.reset()
            on.initialize(0.0, stop_time=STOP)

        benchmark.pedantic(lambda: on.run(n), setup=setup, rounds=3, iterations=1)
    best = {key: min(w) for key, w in walls.items()}
    cell = (ctypes.c_double * 4)()
    store_s = min(timeit.repeat("c[1] = 3.0", globals={"c": cell}, number=100_000, repeat=5)) / 100_000
    stores = 1 + 3 * len(s.components)  # crumb[2] once, crumb[1] before each call batch of each component
    info = {
        "fmus": label,
        "steps": n,
        "components": len(s.components),
        "with_crumb_us_per_step": 1e6 * best["on"] / n,
        "without_crumb_us_per_step": 1e6 * best["off"] / n,
        "overhead_percent": 100.0 * (best["on"] / best["off"] - 1.0),
        "overhead_ns_per_step": 1e9 * (best["on"] - best["off"]) / n,
        "noise_floor_percent": 100.0 * abs(best["control"] / best["on"] - 1.0),
        "ctypes_store_ns": 1e9 * store_s,
        "estimate_percent": 100.0 * stores * store_s / (best["off"] / n),
    }
    benchmark.extra_info.update(info)
    print(f"\n[crumb] {label}: {info['with_crumb_us_per_step']:.2f} us/step with the breadcrumb, "
          f"{info['without_crumb_us_per_step']:.2f} without: {info['overhead_percent']:+.2f} % "
          f"({info['overhead_ns_per_step']:+.0f} ns per step, {len(s.components)} components); two identical "
          f"masters differ by {info['noise_floor_percent']:.2f} %; {stores} stores x "
          f"{info['ctypes_store_ns']:.0f} ns = {info['estimate_percent']:.2f} % expected")
