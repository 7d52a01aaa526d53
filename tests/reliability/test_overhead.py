"""Cost of the breadcrumb in the master's hot loop: under 5 % of a macro step.

``Master.step`` writes the time once per step and a call code before each fmi2 call batch (three per
component). The test times the master's steps on the two-component hostile system and, in the same process
and moment, the same number of breadcrumb writes alone; the ratio is the overhead.
"""

from __future__ import annotations

import ctypes
import time

from orchestrator.master import Master, load_system

N = 4000


def _best(fn, repeat=5) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best / N


def test_breadcrumb_costs_under_5_percent_of_a_step(hostile_system):
    with load_system(hostile_system) as system:
        with Master(system, step_size=1e-6, algorithm="gauss_seidel") as m:
            m.initialize(0.0)
            n_comp = len(m.order)

            def steps():
                for _ in range(N):
                    m.step()

            crumb = (ctypes.c_double * 4)()
            entries = [(i,) for i in range(n_comp)]

            def stores():  # the writes of Master.step (Gauss-Seidel), nothing else
                for n in range(N):
                    c = crumb
                    c[2] = n * 1e-6
                    for entry in entries:
                        i3 = 3 * entry[0]
                        c[1] = i3
                        c[1] = i3 + 1
                        c[1] = i3 + 2

            step_s, store_s = _best(steps), _best(stores)
    ratio = store_s / step_s
    print(f"step {1e6 * step_s:.2f} us, breadcrumb {1e9 * store_s:.0f} ns: {100 * ratio:.2f} %")
    assert ratio < 0.05
