"""Speed of the compiled stepping kernel (orchestrator/kernel) against the Python master, same loop.

The HMBTR loop (levitation parameter set, Gauss-Seidel as the SSD declares) on its pythonfmu FMUs and on
their native (C) variant, at the controller period Ts = 200 us and at Ts/4 (the faithful-timing step),
0.5 simulated seconds. pytest-benchmark times ``Master.run`` with ``kernel=True``; the Python master's time
is measured in the same test (best of 3) and the ratio stored in ``benchmark.extra_info``. Each test also
checks that both paths gave the same outputs bit for bit (a benchmark of a wrong result is worthless).
Goals (issue 11: real-time factor >= 25 at 200 us on native FMUs) are printed, not asserted.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from orchestrator import bench
from orchestrator.master import Master, load_system, n_steps_for

STOP = 0.5


@pytest.fixture(scope="module", params=["pythonfmu", "native"])
def system(request, hmbtr, hmbtr_native):
    s = load_system(hmbtr if request.param == "pythonfmu" else hmbtr_native, parameter_set="levitation")
    yield request.param, s
    s.close()


@pytest.mark.parametrize("step", [2e-4, 5e-5], ids=["Ts", "Ts_over_4"])
def test_bench_kernel_hmbtr(benchmark, system, step):
    label, s = system
    n = n_steps_for(0.0, STOP, step)
    with Master(s, step_size=step, algorithm="gauss_seidel", kernel=True) as master:

        def setup():
            if master.n or master._initialized:
                master.reset()
            master.initialize(0.0, stop_time=STOP)

        y = benchmark.pedantic(lambda: master.run(n), setup=setup, rounds=3, iterations=1)
    ours = bench.time_master(s, n_steps=n, step_size=step, algorithm="gauss_seidel", repeat=3, kernel=True)
    python = bench.time_master(s, n_steps=n, step_size=step, algorithm="gauss_seidel", repeat=3, kernel=False)
    assert np.array_equal(ours["outputs"].view(np.uint64), python["outputs"].view(np.uint64))
    assert np.array_equal(y.view(np.uint64), ours["outputs"].view(np.uint64))
    info = {
        "fmus": label,
        "step_size": step,
        "kernel_us_per_step": 1e6 * ours["wall_time_s"] / n,
        "python_us_per_step": 1e6 * python["wall_time_s"] / n,
        "kernel_real_time_factor": STOP / ours["wall_time_s"],
        "kernel_speedup": python["wall_time_s"] / ours["wall_time_s"],
        "machine": bench.machine_info(),
    }
    benchmark.extra_info.update(info)
    print(f"\nHMBTR {label} h={1e6 * step:g} us: kernel {info['kernel_us_per_step']:.2f} us/step "
          f"(real-time factor {info['kernel_real_time_factor']:.1f}; goal >= 25 at 200 us on native FMUs), "
          f"Python master {info['python_us_per_step']:.2f} us/step, speed-up {info['kernel_speedup']:.1f}")


def test_bench_simulate_vs_advance(benchmark, hmbtr_native, tmp_path):
    """``simulate`` (what ``rotorcosim run`` calls: CSV rows flushed every 0.5 s, side-car status, signal
    guard) against a bare ``Master.advance`` of the same native HMBTR loop at Ts/4, 2 simulated seconds:
    the bookkeeping around the kernel should cost little next to the stepping itself."""
    from orchestrator.master import simulate

    step, stop = 5e-5, 2.0
    s = load_system(hmbtr_native, parameter_set="levitation")
    n = n_steps_for(0.0, stop, step)
    try:
        result = benchmark.pedantic(
            lambda: simulate(s, stop_time=stop, step_size=step, algorithm="gauss_seidel",
                             result_file=tmp_path / "run.csv"),
            rounds=3, iterations=1)
        with Master(s, step_size=step, algorithm="gauss_seidel", record=result.names) as master:
            walls = []
            for _ in range(3):
                if master._initialized:
                    master.reset()
                master.initialize(0.0, stop_time=stop)
                rows = np.empty((n, len(master.record_names)))
                t0 = time.perf_counter()
                master.advance(n, record=rows)
                walls.append(time.perf_counter() - t0)
        assert np.array_equal(rows.view(np.uint64), result.values[1:].view(np.uint64))
    finally:
        s.close()
    ours = benchmark.stats.stats.min
    info = {"simulate_us_per_step": 1e6 * ours / n, "advance_us_per_step": 1e6 * min(walls) / n,
            "overhead_ratio": ours / min(walls), "machine": bench.machine_info()}
    benchmark.extra_info.update(info)
    print(f"\nsimulate {info['simulate_us_per_step']:.2f} us/step (with CSV), Master.advance "
          f"{info['advance_us_per_step']:.2f} us/step: ratio {info['overhead_ratio']:.2f}")
