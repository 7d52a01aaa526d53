"""Speed of one model evaluation in FE model updating: the reduced basis against the full eigen-solve.

Cases: the Briend on-board rotor (6 DOF per node, 28 nodes, journal bearings) against its Table 4 and
critical-speed dataset (8 modes at 5 speeds), and the HMBTR FE rotor (4 DOF per node, 45 nodes) against the
Table 1 critical speeds (3 speeds), each with the candidate change the updater fits best applied (a rotational
spring at a bearing seat). pytest-benchmark times the reduced evaluation
(:class:`orchestrator.calibration.modal.model.ReducedModes`); the full solve of the same model is timed in the
same run and the ratio stored in ``benchmark.extra_info`` (> 1: the reduced basis is faster). The residuals of
both must agree to 1e-3 sigma (asserted: a fast wrong answer is not a speed-up).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from fmus.rotor._threads import single_thread_blas
from orchestrator.calibration.modal.candidates import library
from orchestrator.calibration.modal.model import ReducedModes, predict
from orchestrator.calibration.modal.update import load_inputs

ROOT = Path(__file__).resolve().parents[1]


CASES = {
    "briend": ("examples/onboard_rotor/rotor.toml", "briend_table4.toml", "HB2", 5.0e3),
    "hmbtr_critical": ("examples/hmbtr/rotor_fe.toml", "hmbtr_table1_critical.toml", "AMB_DE", 8.6e3),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bench_modal_updating_evaluation(benchmark, case):
    rotor, dataset, seat, k_rot = CASES[case]
    rf, data = load_inputs(ROOT / rotor, ROOT / "tests/calibration_modal/seeds" / dataset)
    cand = next(c for c in library() if c.name == "seat_rotational_stiffness")
    d = rf.definition()
    target = next(t for t in cand.targets(rf, d) if seat in t.label)
    new = cand.apply(rf, target, {"k_rot": k_rot})[0]
    with single_thread_blas():
        solver = ReducedModes(rf, data, predict(rf, data))
        assert solver.ok
        reduced = benchmark.pedantic(lambda: predict(new, data, solver=solver), rounds=10, iterations=1)
        t_red = _time(lambda: predict(new, data, solver=solver))  # own timer: works with --benchmark-disable
        t_full = _time(lambda: predict(new, data))
        full = predict(new, data)
    assert np.max(np.abs(reduced.residual - full.residual)) < 1e-3
    benchmark.extra_info.update(full_s=t_full, reduced_s=t_red, speedup=t_full / t_red)
    print(f"\nmodal updating evaluation ({case}): reduced {1e3 * t_red:.1f} ms, full {1e3 * t_full:.1f} ms, "
          f"ratio {t_full / t_red:.1f}x")


def _time(fn, repeat=5):
    fn()
    t = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t) / repeat
