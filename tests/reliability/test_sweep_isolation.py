"""A sweep point whose FMU crashes or hangs its Dask worker: a per-point error naming component, call, time.

Points run the hostile system through :func:`orchestrator.sweep.map_points` on a real LocalCluster (2 worker
processes), which guards them with :func:`orchestrator.isolation.sweep_guard`; the healthy points' results
are kept, and the lost ones come back through ``on_lost`` with the reason.
"""

from __future__ import annotations

import pytest
from _hostile import record_case, sweep_point

from orchestrator.sweep import map_points


@pytest.mark.slow
def test_dead_and_hung_workers_name_the_fmu_call(hostile_system):
    # One dying point per sweep: map_points' payload is scattered to the workers, and a sweep in which every
    # worker holding it dies loses it (reported to the owner of orchestrator/sweep.py).
    results = []
    for bad in (1, 3):  # 1 segfaults at t = 0.5 s, 3 hangs there
        results += map_points(sweep_point, [(hostile_system, m) for m in (0, bad, 0)], n_workers=2,
                              progress=False, allowed_failures=0, step_timeout=2.0, on_lost=lambda point, why: why)
    for i in (0, 2, 3, 5):
        assert results[i] == pytest.approx(1.0, abs=1e-12)  # y_ramp = t at t = 1 s
    results = [None, results[1], None, results[4]]
    assert "died 1 time(s) on this point; last: component 'hostile': fmi2DoStep at t=0.5 s" in results[1]
    assert "component 'hostile': fmi2DoStep at t=0.5 s did not return within 2 s" in results[3], results[3]
    record_case("sweep worker", "segfault in a Dask worker", clear_error=True, isolated=True, message=results[1])
    record_case("sweep worker", "hang in a Dask worker", clear_error=True, isolated=True, message=results[3])
