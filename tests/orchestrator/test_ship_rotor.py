"""Ship-mounted rotor under active control (examples/ship_rotor, seed 001): the co-simulated loop (ship FMU ->
rotor FMU base inputs, amplifier, controller) against the linear evaluator of the gain study, and bad base motion."""

import numpy as np
import pytest

from orchestrator.errors import FmuStepError
from orchestrator.master import load_system, simulate
from orchestrator.runners.ship import ship_actuator_check, ship_periodic_base
from orchestrator.studies.gain_design import LAWS, build_loop, evaluate, response_series, run_study

SPEED = 1000 * np.pi / 30


def test_table_ii_actuator_implies_a_2_mm_gap_and_45_degree_poles(tmp_path):
    r = ship_actuator_check(tmp_path)
    assert r["implied_gap_mm"] == pytest.approx(5 * 355.43 / 0.89e6 * 1e3, rel=1e-12)
    assert r["k_i_poles_at_45deg"] == pytest.approx(355.43, rel=0.005)  # the force law, not a fit: 356.6 N/A


def test_cosimulated_seakeeping_loop_matches_the_linear_evaluator_after_the_start_transient(built_examples):
    """PID of Table VII, 6 s of the example's sea state: co-simulation (sampled controller at 1e-4 s, rotor with the
    frame-rate terms) vs the continuous linear closed loop of orchestrator/studies/gain_design.py."""
    example = built_examples / "ship_rotor"
    T, dt = 6.0, 0.005
    loop = build_loop(example, duration_s=T, settle_s=0.0, dt=dt)
    t, disk, current = response_series(loop, "pid", LAWS["pid"][1])
    system = load_system(example, parameter_set="law_pid")
    try:
        h = system.structure.step_size
        r = simulate(system, stop_time=T, step_size=h, algorithm="gauss_seidel",
                     inputs={"speed": lambda tt: np.full_like(tt, SPEED)})
    finally:
        system.close()
    k = np.round(t / h).astype(int)
    late = t >= 4.0  # the start transient rings the lightly damped rotor modes differently (sampled vs continuous)
    for name, ev in (("disk_x", disk[:, 0]), ("disk_y", disk[:, 1]), ("current_x", current[:, 0]),
                     ("current_y", current[:, 1])):
        cs = np.asarray(r[name])[k]
        assert np.abs(cs[late]).max() > (1e-6 if name.startswith("disk") else 1e-3)
        assert np.abs(cs[late] - ev[late]).max() < 0.08 * np.abs(cs[late]).max(), name  # measured 3-5 %


def test_gain_study_front_is_non_dominated_and_the_choice_minimizes_the_product(built_examples):
    loop = build_loop(built_examples / "ship_rotor", duration_s=8.0, settle_s=3.0)
    st = run_study(loop, "pid", samples=16, scheduler="serial", progress=False)
    F = st.objectives
    finite = np.isfinite(F).all(axis=1)
    for i in np.flatnonzero(st.pareto):
        assert not np.any(np.all(F[finite] <= F[i], axis=1) & np.any(F[finite] < F[i], axis=1))
    front = np.flatnonzero(st.pareto)
    assert st.chosen in front and F[st.chosen].prod() == pytest.approx(F[front].prod(axis=1).min())
    # Lower gains spend less current and let the disk move more: the front is a real trade-off.
    assert F[front, 0].max() > F[front, 0].min() and F[front, 1].max() > 1.5 * F[front, 1].min()
    table = evaluate(loop, "pid", LAWS["pid"][1])
    assert table.stable and np.allclose(st.reference, table.objectives(loop.gap, loop.bias))


def test_base_rotation_beyond_the_declared_validity_stops_with_the_input_named(built_examples):
    with pytest.raises(FmuStepError, match=r"base\.wz .*beyond the declared validity base\.max_angular_velocity"):
        ship_periodic_base(built_examples / "ship_rotor", law="pid", motion="roll", amplitude_rad=20.0,
                           frequency_rad_s=2.0, duration_s=0.2, settle_s=0.0)


def test_ship_motion_beyond_its_small_angle_validity_stops_the_run_with_the_angle_named(built_examples):
    # a coarse step for a quick stop; the controller sampled at it (the master refuses a step that does not
    # divide the sample period): the ship's validity stop is what is tested
    system = load_system(built_examples / "ship_rotor", parameter_set="law_pid",
                         overrides={"ship.max_angle": 1e-5, "controller.sample_period": 1e-3})
    try:
        r = simulate(system, stop_time=2.0, step_size=1e-3, algorithm="gauss_seidel",
                     inputs={"speed": lambda tt: np.full_like(tt, SPEED)})
    finally:
        system.close()
    assert r.stopped_early and "beyond the declared validity max_angle" in r.stopped_early
    assert any(a in r.stopped_early for a in ("roll", "pitch", "yaw"))


# Faithful sampled-data timing (controller samples at the step start, holds its command; amplifier F_mean):
# the PD law (kd = 2659 A s/m on an ideal current source) needs Ts <= 1e-5 s (2e-5: spectral radius 1.025,
# 5e-5: 1.45; the old coupling's one sample of lead had it stable at 5e-5), FE/MRPID 2e-5 s (5e-5: 1.0009).
# The sampled-data reference (orchestrator/reference) agrees: PD at 1e-4 s has radius 1.98 there too.
@pytest.mark.parametrize(("law", "step", "stable"), [("pd", 1e-5, True), ("pid", 5e-5, True), ("te", 5e-5, True),
                                                     ("fe", 2e-5, True), ("pd", 2e-5, False), ("fe", 5e-5, False)])
def test_sampled_loop_is_stable_at_the_example_steps_and_not_beyond(built_examples, law, step, stable):
    """Spectral radius of the discrete analytic loop (rotor, ideal amplifier, sampled law, Gauss-Seidel) at the
    steps the reproduction uses, and at the next coarser one where PD and FE/MRPID diverge."""
    from orchestrator.linear_providers import loop_from_system

    system = load_system(built_examples / "ship_rotor" / "periodic_base.ssd", parameter_set=f"law_{law}",
                         overrides={"controller.sample_period": step})
    try:
        A = loop_from_system(system, step_size=step, algorithm="gauss_seidel").state_space().A
    finally:
        system.close()
    radius = np.abs(np.linalg.eigvals(A)).max()
    assert (radius < 1.0) == stable, radius
