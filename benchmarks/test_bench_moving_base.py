"""Cost of the moving-base terms in the rotor FMU: the ship rotor's control loop with and without base rotation.

examples/ship_rotor/periodic_base.ssd (rotor + amplifier + controller, PID law, Gauss-Seidel at 5e-5 s), 0.5 s:
once with a periodic roll and pitch of the base (the rotor FMU steps by ETDRK2 with the time-varying terms), once
with the base at rest (exact ZOH, one mat-vec pair). Both timed in the same run; the ratio is the price of the
frame rotation. Printed and stored in ``benchmark.extra_info``, not asserted.
"""

from __future__ import annotations

import numpy as np

from orchestrator import bench
from orchestrator.master import load_system, simulate

H, STOP = 5e-5, 0.5


def _inputs(rotating: bool):
    w = 2.0
    base = {"speed": 1000 * np.pi / 30, "base_gy": -9.81}
    if rotating:
        base.update({"base_wz": lambda t: 0.2 * np.cos(w * t), "base_alphaz": lambda t: -0.2 * w * np.sin(w * t),
                     "base_wx": lambda t: 0.1 * np.cos(5 * t), "base_alphax": lambda t: -0.5 * np.sin(5 * t)})
    return base


def _run(system, rotating):
    n = int(round(STOP / H))
    t = np.arange(n + 1) * H
    inputs = {k: (v(t) if callable(v) else np.full_like(t, v)) for k, v in _inputs(rotating).items()}
    return simulate(system, stop_time=n * H, step_size=H, algorithm="gauss_seidel", inputs=inputs)


def test_bench_ship_rotor_loop_with_base_rotation(benchmark, ship_rotor):
    system = load_system(ship_rotor / "periodic_base.ssd", parameter_set="law_pid",
                         overrides={"controller.sample_period": H})
    try:
        r = benchmark.pedantic(lambda: _run(system, True), rounds=3, iterations=1)
        rot = min(_run(system, True).wall_time for _ in range(2))
        still = min(_run(system, False).wall_time for _ in range(2))
    finally:
        system.close()
    n = int(round(STOP / H))
    assert np.all(np.isfinite(np.asarray(r["disk_x"])))
    info = {"us_per_step_rotating": 1e6 * rot / n, "us_per_step_at_rest": 1e6 * still / n,
            "rotation_cost_ratio": rot / still,
            "rotor_do_step_share_rotating": r.step_time.get("rotor", 0.0) / r.wall_time,
            "machine": bench.machine_info()}
    benchmark.extra_info.update(info)
    print(f"\nship rotor loop, 3 FMUs, {n} steps: base rotating {info['us_per_step_rotating']:.1f} us/step, at rest "
          f"{info['us_per_step_at_rest']:.1f} us/step (ratio {info['rotation_cost_ratio']:.2f})")
