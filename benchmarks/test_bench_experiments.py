"""Wall time of the HMBTR experiments: stepped sine (100 points), multisine FRF matrix, calibration.

Every run goes through the co-simulation (``SystemSimulator``, Gauss-Seidel, the SSD's declared scheme)
and Dask's default scheduler (``scheduler=None``: a temporary LocalCluster of 2 worker processes, whose
start-up is part of the figure, as a user pays it). The goals of the performance issue are stored in
``benchmark.extra_info`` and printed beside the measured time, not asserted. One round each: these take
tens of seconds.

The calibration dataset is made as a user would (``rotorcosim identify`` with a housing mode under the
NDE bearing: pedestal 5 kg at 150 Hz), outside the timed part.
"""

from __future__ import annotations

import json
import os
import time

import pytest

from orchestrator.cli import main
from orchestrator.experiments import (
    ExperimentIncomplete,
    load_experiment,
    multisine,
    parse_experiment,
    run_experiment,
    stepped_sine,
)
from orchestrator.experiments.runner import _settling_loop
from orchestrator.experiments.settling import LoopDecomposition
from orchestrator.master import SystemSimulator

GOALS_S = {"stepped_sine_100": 120.0, "multisine_2x2": 20.0, "calibrate_2x2": 180.0,
           "stepped_sine_shipped_native": 30.0}


def _stepped_sine_100(hmbtr):
    path = hmbtr / "experiments" / "stepped_sine.toml"
    text = path.read_text(encoding="utf-8")
    old = "points = 50"
    assert old in text, "stepped_sine.toml changed: update the 100-point benchmark"
    return parse_experiment(text.replace(old, "points = 100"), file=str(path))


def _report(benchmark, name, wall, **extra):
    benchmark.extra_info.update(wall_s=wall, goal_s=GOALS_S[name], **extra)
    print(f"\n{name}: {wall:.1f} s (goal < {GOALS_S[name]:g} s)")


def _simulated_s(exp, module) -> float:
    """Simulated time summed over the experiment's runs [s] (what the workers integrate)."""
    return sum(run.n_steps for run in module.plan(exp, exp.step_size)) * exp.step_size


def _timed_pedantic(benchmark, fn):
    """Run ``fn`` once under pytest-benchmark; also return its wall time from our own timer."""
    box = {}

    def target():
        t0 = time.perf_counter()
        box["result"] = fn()
        box["wall"] = time.perf_counter() - t0

    benchmark.pedantic(target, rounds=1, iterations=1)
    return box["result"], box["wall"]


def _run_allowing_unsettled(exp, sim):
    """run_experiment; an incomplete result (some runs not settled) still times every run: keep it."""
    try:
        return run_experiment(exp, sim, scheduler=None, n_workers=2, progress=False), None
    except ExperimentIncomplete as exc:
        return exc.partial, str(exc)


def test_bench_stepped_sine_100_points(benchmark, hmbtr):
    exp = _stepped_sine_100(hmbtr)
    sim = SystemSimulator(str(hmbtr), algorithm="gauss_seidel")
    (frf, incomplete), wall = _timed_pedantic(benchmark, lambda: _run_allowing_unsettled(exp, sim))
    # Every run was simulated even if some did not settle (the settle check is an analysis verdict, not
    # a shortcut), so the time is the full workload; the verdict is recorded beside it.
    assert frf is not None
    sim_s = _simulated_s(exp, stepped_sine)
    _report(benchmark, "stepped_sine_100", wall, points=100, workers=2, incomplete=incomplete, simulated_s=sim_s)
    print(f"  ({sim_s:.0f} s simulated in {len(stepped_sine.plan(exp, exp.step_size))} runs)")
    if incomplete:
        print(f"  (result incomplete: {incomplete})")


def test_bench_stepped_sine_shipped_native(benchmark, hmbtr_native):
    # Issue 15: the shipped stepped sine (50 log points x 2 inputs = 100 runs, settle = "auto") on the
    # native FMUs, 2 workers, planning (loop model + settle times from the poles) included.
    exp = load_experiment(hmbtr_native / "experiments" / "stepped_sine.toml")
    sim = SystemSimulator(str(hmbtr_native), algorithm="gauss_seidel")
    (frf, incomplete), wall = _timed_pedantic(benchmark, lambda: _run_allowing_unsettled(exp, sim))
    assert frf is not None
    settling = frf.settling
    _report(benchmark, "stepped_sine_shipped_native", wall, runs=len(settling), workers=2,
            incomplete=incomplete, load_average=os.getloadavg(),
            settle_s_sum=sum(r["settle_s"] for r in settling),
            extensions=sum(r["extensions"] for r in settling),
            not_settled=sum(not r["settled"] for r in settling))
    print(f"  ({len(settling)} runs, load average {os.getloadavg()[0]:.1f}; settle summed "
          f"{benchmark.extra_info['settle_s_sum']:.1f} s, extensions {benchmark.extra_info['extensions']}, "
          f"not settled {benchmark.extra_info['not_settled']})")


def test_bench_settle_planning(benchmark, hmbtr_native):
    # The client-side settle planning of the shipped stepped sine (100 runs) on the HMBTR loop model:
    # modal form (LoopDecomposition, default) against exact binary powers of A only (its fallback), both
    # single-threaded BLAS, same loop, same run. Both must give the same settle lengths.
    exp = load_experiment(hmbtr_native / "experiments" / "stepped_sine.toml")
    sim = SystemSimulator(str(hmbtr_native), algorithm="gauss_seidel")
    t0 = time.perf_counter()
    loop = _settling_loop(exp, sim, exp.step_size)
    loop_s = time.perf_counter() - t0

    def modal():
        return stepped_sine.plan(exp, exp.step_size, loop=loop)

    runs = benchmark.pedantic(modal, rounds=3, iterations=1)
    of = LoopDecomposition.of
    LoopDecomposition.of = classmethod(lambda cls, A: _without_modal_form(of(A)))
    try:
        t0 = time.perf_counter()
        peer = stepped_sine.plan(exp, exp.step_size, loop=loop)
        peer_s = time.perf_counter() - t0
    finally:
        LoopDecomposition.of = of
    assert [r.settle_steps for r in runs] == [r.settle_steps for r in peer]
    modal_s = benchmark.stats.stats.min
    benchmark.extra_info.update(runs=len(runs), states=loop.A.shape[0], loop_model_s=loop_s,
                                binary_powers_s=peer_s, speedup=peer_s / modal_s, load_average=os.getloadavg())
    print(f"\nsettle planning, {len(runs)} runs, {loop.A.shape[0]}-state loop: modal {modal_s:.3f} s, "
          f"binary powers {peer_s:.3f} s ({peer_s / modal_s:.1f}x); loop model {loop_s:.2f} s; "
          f"load average {os.getloadavg()[0]:.1f}")


def _without_modal_form(decomposition):
    from dataclasses import replace

    return replace(decomposition, s0=None, lam=None, ZV=None, M0=None, powers=[decomposition.Ab])


def test_bench_multisine_2x2(benchmark, hmbtr):
    exp = load_experiment(hmbtr / "experiments" / "multisine.toml")
    sim = SystemSimulator(str(hmbtr), algorithm="gauss_seidel")
    frf, wall = _timed_pedantic(
        benchmark, lambda: run_experiment(exp, sim, scheduler=None, n_workers=2, progress=False)
    )
    assert frf.frequency_hz.size > 10
    sim_s = _simulated_s(exp, multisine)
    _report(benchmark, "multisine_2x2", wall, lines=int(frf.frequency_hz.size), workers=2, simulated_s=sim_s)
    print(f"  ({sim_s:.1f} s simulated in {len(multisine.plan(exp, exp.step_size))} runs)")


@pytest.fixture(scope="module")
def housing_mode_dataset(hmbtr, tmp_path_factory):
    out = tmp_path_factory.mktemp("calib") / "dataset"
    t0 = time.perf_counter()
    code = main(
        [
            "identify",
            str(hmbtr),
            "--experiment",
            str(hmbtr / "experiments" / "multisine.toml"),
            "--out",
            str(out),
            "--param",
            "rotor.pedestal.AMB_NDE.mass=5",
            "--param",
            "rotor.pedestal.AMB_NDE.frequency_hz=150",
            "--no-progress",
            "--json",
        ]
    )
    assert code == 0
    return out, time.perf_counter() - t0


def test_bench_calibrate_2x2(benchmark, hmbtr, housing_mode_dataset, tmp_path, capsys):
    data, identify_s = housing_mode_dataset
    capsys.readouterr()
    out = tmp_path / "calibrated"
    code, wall = _timed_pedantic(
        benchmark, lambda: main(["calibrate", str(hmbtr), "--data", str(data), "--out", str(out), "--json"])
    )
    assert code == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    effects = [e["type"] for e in report["effects"]]
    _report(
        benchmark,
        "calibrate_2x2",
        wall,
        identify_s=identify_s,
        effects=effects,
        error_before=report["error_before"],
        error_after=report["error_after"],
    )
    print(f"  (dataset by rotorcosim identify: {identify_s:.1f} s; effects found: {effects})")
