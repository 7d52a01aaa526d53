"""Scaling of a 400-run sweep from 1 to 2 Dask workers (issue 15).

The sweep: the shipped HMBTR stepped sine (``experiments/stepped_sine.toml``, settle = "auto") with 200 log
points instead of 50, each input in turn = 400 independent runs, on the native FMUs (as ``rotorcosim
build-fmus`` installs them). The runs are planned once (loop model, settle times from the poles) outside the
timed part; then the same runs go through :func:`orchestrator.sweep.map_points` in this process
(``"serial"``: the work itself), on a temporary LocalCluster of 1 worker and of 2 workers. Each cluster
figure includes its start-up and shutdown, as a user pays them, and is split into start-up / runs /
shutdown. pytest-benchmark times the 2-worker sweep; the others are measured in the same test. All three
must give the same FRF points bit for bit.

On the project's 2-core machine the ideal speed-up is below 2 (the client, the scheduler and the other
jobs of a shared machine take their share); the serial fraction is the Amdahl estimate
``s = 2 T_2 / T_1 - 1`` from the 1- and 2-worker times.
"""

from __future__ import annotations

import os
import time
from functools import partial

import numpy as np

from orchestrator.experiments import parse_experiment
from orchestrator.experiments.runner import _KIND_MODULES, _execute, _plan_with_loop
from orchestrator.experiments.runs import RunFailure
from orchestrator.master import SystemSimulator
from orchestrator.sweep import map_points, open_scheduler

POINTS = 200  # frequencies per input: 2 inputs -> 400 runs


def _experiment(hmbtr):
    path = hmbtr / "experiments" / "stepped_sine.toml"
    text = path.read_text(encoding="utf-8")
    old = "points = 50"
    assert old in text, "stepped_sine.toml changed: update the 400-run sweep benchmark"
    return parse_experiment(text.replace(old, f"points = {POINTS}"), file=str(path))


def _sweep(fn, runs, sim, scheduler, n_workers=None):
    """``(outcomes, {"start_s", "runs_s", "close_s", "total_s"})`` of one sweep."""
    t0 = time.perf_counter()
    with open_scheduler(scheduler, len(runs), n_workers=n_workers) as where:
        t1 = time.perf_counter()
        out = map_points(fn, runs, scheduler=where, progress=False, bundles=sim.bundles)
        t2 = time.perf_counter()
    t3 = time.perf_counter()
    return out, {"start_s": t1 - t0, "runs_s": t2 - t1, "close_s": t3 - t2, "total_s": t3 - t0}


def _frf_points(outcomes) -> list:
    """Per run the FRF column's bytes, or the failure's reason (a run that does not settle still counts)."""
    return [part.reason if isinstance(part, RunFailure) else np.ravel(part[0]).tobytes() for part, _ in outcomes]


def test_bench_sweep_400_runs_1_vs_2_workers(benchmark, hmbtr_native):
    exp = _experiment(hmbtr_native)
    sim = SystemSimulator(str(hmbtr_native), algorithm="gauss_seidel")
    h = exp.step_size
    runs = _plan_with_loop(_KIND_MODULES[exp.kind], exp, sim, h)
    assert len(runs) == 2 * POINTS
    fn = partial(_execute, exp, sim, h)
    serial, t_serial = _sweep(fn, runs, sim, "serial")
    one, t_one = _sweep(fn, runs, sim, None, n_workers=1)
    box = {}

    def two_workers():
        box["out"], box["t"] = _sweep(fn, runs, sim, None, n_workers=2)

    benchmark.pedantic(two_workers, rounds=1, iterations=1)
    two, t_two = box["out"], box["t"]
    ref = _frf_points(serial)
    assert _frf_points(one) == ref and _frf_points(two) == ref
    failed = sum(isinstance(part, RunFailure) for part, _ in serial)
    speedup = t_one["total_s"] / t_two["total_s"]
    speedup_runs = t_one["runs_s"] / t_two["runs_s"]
    simulated = sum(r.n_steps for r in runs) * h
    info = {
        "runs": len(runs),
        "runs_failed": failed,
        "simulated_s": simulated,
        "serial": t_serial,
        "one_worker": t_one,
        "two_workers": t_two,
        "speedup": speedup,
        "speedup_runs_only": speedup_runs,
        "serial_fraction": 2.0 / speedup - 1.0,
        "serial_fraction_runs_only": 2.0 / speedup_runs - 1.0,
        "load_average": os.getloadavg(),
    }
    benchmark.extra_info.update(info)

    def fmt(t):
        return (f"{t['total_s']:.1f} s (start {t['start_s']:.1f}, runs {t['runs_s']:.1f}, "
                f"close {t['close_s']:.1f})")

    print(f"\n400-run sweep ({simulated:.0f} s simulated, {failed} runs failed): in-process "
          f"{t_serial['total_s']:.1f} s; 1 worker {fmt(t_one)}; 2 workers {fmt(t_two)}")
    print(f"  speed-up 1 -> 2 workers {speedup:.2f} (runs only {speedup_runs:.2f}); serial fraction "
          f"{info['serial_fraction']:.2f} (runs only {info['serial_fraction_runs_only']:.2f}); "
          f"load average {os.getloadavg()[0]:.1f}")
