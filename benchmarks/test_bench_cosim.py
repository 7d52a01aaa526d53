"""Speed of the HMBTR closed loop: our master against the monolithic state space and libcosim.

The loop is the HMBTR example (rotor + amplifier + controller FMUs, Gauss-Seidel at 200 us) with the
levitation parameter set (the rotor starts 0.1 mm off centre), 2 simulated seconds. pytest-benchmark
times ``Master.run`` (FMU loading excluded); the monolithic loop and libcosim are timed in the same run
with :mod:`orchestrator.bench` and their ratios stored in ``benchmark.extra_info`` (ratios > 1: ours is
faster). Benchmarks measure; the goals (real-time factor >= 10, >= 5x libcosim) are printed, not asserted.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from orchestrator import bench
from orchestrator.master import Master, load_system, n_steps_for

H, STOP = 2e-4, 2.0
N = n_steps_for(0.0, STOP, H)


@pytest.fixture(scope="module")
def system(hmbtr):
    s = load_system(hmbtr, parameter_set="levitation")
    yield s
    s.close()


def test_bench_hmbtr_cosim_loop(benchmark, system):
    with Master(system, step_size=H, algorithm="gauss_seidel") as master:

        def setup():
            if master.n or master._initialized:
                master.reset()
            master.initialize(0.0, stop_time=STOP)

        y = benchmark.pedantic(lambda: master.run(N), setup=setup, rounds=3, iterations=1)
        do_step = master.timing()
    assert y.shape == (N + 1, 2) and np.all(np.isfinite(y))
    # own timers (work with --benchmark-disable too), best of 3 like the other figures
    ours = bench.time_master(system, n_steps=N, step_size=H, algorithm="gauss_seidel", repeat=3)
    mono = bench.time_monolithic(system, n_steps=N, step_size=H, algorithm="gauss_seidel", repeat=3)
    rtf = STOP / ours["wall_time_s"]
    info = {
        "us_per_step": 1e6 * ours["wall_time_s"] / N,
        "real_time_factor": rtf,
        "do_step_s_all_rounds": do_step,
        "monolithic_us_per_step": 1e6 * mono["wall_time_s"] / N,
        "monolithic_ratio": ours["wall_time_s"] / mono["wall_time_s"],
        "goal_real_time_factor": bench.GOALS["real_time_factor"],
        "machine": bench.machine_info(),
    }
    line = (
        f"\nHMBTR Gauss-Seidel {N} steps: ours {info['us_per_step']:.1f} us/step (real-time factor "
        f"{rtf:.2f}, goal >= 10), monolithic {info['monolithic_us_per_step']:.2f} us/step "
        f"({mono['states']} states), ours/monolithic {info['monolithic_ratio']:.0f}"
    )
    if importlib.util.find_spec("libcosimpy") is not None:
        lib = bench.time_libcosim(system, n_steps=N, step_size=H, repeat=1)
        jac = bench.time_master(bench.flat_system(system), n_steps=N, step_size=H, algorithm="jacobi", repeat=1)
        info.update(
            libcosim_us_per_step=1e6 * lib["wall_time_s"] / N,
            ours_jacobi_us_per_step=1e6 * jac["wall_time_s"] / N,
            libcosim_ratio=lib["wall_time_s"] / jac["wall_time_s"],
            libcosim_ratio_vs_gauss_seidel=lib["wall_time_s"] / ours["wall_time_s"],
            goal_libcosim_ratio=bench.GOALS["libcosim_ratio"],
        )
        line += (
            f"\n  libcosim {info['libcosim_us_per_step']:.1f} us/step vs ours Jacobi (same run) "
            f"{info['ours_jacobi_us_per_step']:.1f}: ratio {info['libcosim_ratio']:.2f} (goal >= 5); "
            f"vs ours Gauss-Seidel {info['libcosim_ratio_vs_gauss_seidel']:.2f}"
        )
    benchmark.extra_info.update(info)
    print(line)


def test_bench_hmbtr_monolithic_state_space(benchmark, system):
    from orchestrator.linear_providers import loop_from_system

    ss = loop_from_system(system, step_size=H, algorithm="gauss_seidel").state_space()
    A, B, C, D = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
    u = np.zeros((N + 1, B.shape[1]))
    wall = benchmark.pedantic(lambda: bench._step_state_space([(A, B, C, D)], u)[0], rounds=3, iterations=1)
    benchmark.extra_info.update(us_per_step=1e6 * wall / N, states=A.shape[0])
