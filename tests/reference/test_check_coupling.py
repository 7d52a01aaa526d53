"""``rotorcosim check-coupling`` on every example that has a linear model, and its bad-input messages.

What is asserted is physics that the report must show, not its numbers: the reference's poles are those
of the independent sampled-data model; the co-simulation error shrinks when the step does (the coupling
error is O(h)); the largest passing step found by the search passes and the next larger candidate does not.
"""

import json
import warnings

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.coupling_check import Tolerances, check_coupling, largest_passing_step
from orchestrator.master import load_system
from orchestrator.reference import continuous_poles, reference_from_system, spectral_radius

EXAMPLES = ["hmbtr", "hmbtr_modal", "ship_rotor/periodic_base.ssd", "onboard_rotor", "pmb_viscoelastic"]


def _run(capsys, *argv):
    code = main(["check-coupling", *map(str, argv), "--json"])
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if code == 0 else None), captured.err


@pytest.mark.parametrize("example", EXAMPLES)
def test_runs_on_every_example_with_a_linear_model(built_examples, capsys, example):
    path = built_examples / example
    code, out, err = _run(capsys, path, "--no-search")
    assert code == 0, err
    assert out["channels"], "every example has at least one input -> output path"
    for c in out["channels"]:
        assert c["passed"] == (c["worst_db"] <= 0.5 and c["worst_deg"] <= 3.0)
        assert 5.0 <= c["worst_db_hz"] <= 1000.0 and 5.0 <= c["worst_deg_hz"] <= 1000.0
    assert out["passed"] == (all(c["passed"] for c in out["channels"]) and all(p["passed"] for p in out["poles"]))
    with load_system(path) as system:
        ref = reference_from_system(system)
    if ref.controller is not None:
        assert out["reference_spectral_radius"] == pytest.approx(spectral_radius(ref), rel=1e-12)
    # Every reported reference pole is a pole of the reference.
    s = continuous_poles(ref)
    for p in out["poles"]:
        assert np.min(np.abs(np.abs(s) / (2 * np.pi) - p["reference_hz"])) < 1e-9 * p["reference_hz"]


def test_error_shrinks_with_the_step_and_the_search_is_consistent(built_examples):
    """HMBTR, Gauss-Seidel: the FRF error at h = Ts/4 is below the one at Ts/2 (first order: about half),
    and with tolerances between those two errors the search returns Ts/4 (Ts, Ts/2 fail; Ts/4 passes)."""
    with load_system(built_examples / "hmbtr") as system, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = reference_from_system(system)
        Ts = ref.sample_period
        reps = {n: check_coupling(system, step_size=Ts / n, algorithm="gauss_seidel", reference=ref, points=120)
                for n in (2, 4)}
        e2, e4 = (reps[n].to_dict() for n in (2, 4))
        assert e4["worst_deg"] < 0.75 * e2["worst_deg"]
        assert e4["worst_pole_rel_shift"] < 0.75 * e2["worst_pole_rel_shift"]
        tol = Tolerances(db=0.5 * (e2["worst_db"] + e4["worst_db"]) if e4["worst_db"] < e2["worst_db"] else 1e3,
                         deg=0.5 * (e2["worst_deg"] + e4["worst_deg"]),
                         pole_rel=1.0, pole_zeta=1.0)
        res = largest_passing_step(system, "gauss_seidel", tolerances=tol, reference=ref, points=120)
    assert res["step_size"] == pytest.approx(Ts / 4)
    assert [t["passed"] for t in res["tried"]] == [False, False, True]


def test_system_without_a_linear_model_is_refused(built_examples, capsys):
    code, _, err = _run(capsys, built_examples / "ship_rotor", "--no-search")  # the ship FMU (seakeeping)
    assert code == 2
    assert "check-coupling needs a linear model of every component; 'ship' has none" in err
    assert "check a variant of the system without it, with what it feeds the rest as system inputs" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_step_that_does_not_divide_the_period_is_refused(built_examples, capsys):
    code, _, err = _run(capsys, built_examples / "hmbtr", "--step", "3e-5", "--no-search")
    assert code == 2
    assert "does not divide the controller period" in err and len(err.strip().splitlines()) == 1


def test_delay_longer_than_the_period_is_refused(built_examples, capsys):
    code, _, err = _run(capsys, built_examples / "hmbtr", "--param", "controller.extra_delay=3e-4",
                        "--no-search")
    assert code == 2
    assert "longer than the period" in err and "extra_delay" in err


def test_plot_is_written(built_examples, capsys, tmp_path):
    code, out, err = _run(capsys, built_examples / "hmbtr", "--no-search", "--fmin", "50", "--fmax", "600",
                          "--plot", tmp_path / "c.png")
    assert code == 0, err
    assert (tmp_path / "c.png").stat().st_size > 10_000


def test_pass_through_outputs_are_recorded_one_step_late(built_examples, tmp_path):
    """hmbtr's outputs y_* are the controller's pass-through ch_k.v: read after the controller's step, the
    record of t_{n+1} shows ch_k.y as set before it, the rotor's value of t_n (Jacobi; Gauss-Seidel with the
    controller first, the declared order). With the rotor stepped before the controller, Gauss-Seidel hands
    the controller the rotor's t_{n+1} value: no lag."""
    import re
    import shutil

    from orchestrator.coupling_check import record_lags

    with load_system(built_examples / "hmbtr") as system:
        ref = reference_from_system(system)
        assert record_lags(system, ref, "jacobi") == {"y_DE_x": 1, "y_NDE_x": 1}
        assert record_lags(system, ref, "gauss_seidel") == {"y_DE_x": 1, "y_NDE_x": 1}
    root = tmp_path / "hmbtr"
    shutil.copytree(built_examples / "hmbtr", root)
    ssd = root / "SystemStructure.ssd"
    text, n = re.subn(r'order="[^"]*"', 'order="rotor controller amplifier"', ssd.read_text())
    assert n == 1
    ssd.write_text(text)
    with load_system(root) as system:
        assert record_lags(system, reference_from_system(system), "gauss_seidel") == {}
