"""``rotorcosim check-coupling`` passes on every example's DECLARED configuration (issue 16, "done when").

Each example is checked with the scheme, order and step its SSD declares, against the sampled-data
reference (:mod:`orchestrator.reference`), with the issue's tolerances: 0.5 dB and 3 degrees on every
input -> output channel from 5 Hz to 1 kHz, and no pole in that band moved by more than 1 % in natural
frequency or 0.002 in damping ratio. The reference holds the system inputs over the macro step, as the
master defines them, and samples the outputs at the communication points, as the record does; what is left
is the coupling error of the components with one another.

Declared configurations (each the largest step of its search that passes; numbers measured when chosen):
hmbtr, hmbtr_modal Gauss-Seidel at Ts/4 = 50 us; onboard_rotor one exact FMU (no coupling);
pmb_viscoelastic (both SSDs) Gauss-Seidel at 2.5 us: the structure holds the ring forces over the step, which
moves the 470 Hz stator mode's damping ratio by -0.0109 at 20 us, -0.0055 at 10 us, -0.0027 at 5 us,
-0.0014 at 2.5 us (first order in h; FRFs within 0.05 dB / 0.41 deg there); ship_rotor/periodic_base.ssd
Gauss-Seidel at Ts/4 = 25 us: the heavily damped 105 Hz pole (zeta 0.604) moves by +0.0044 at h = Ts,
+0.0022 at Ts/2, +0.0011 at Ts/4 (0.03 dB, 0.19 deg). hmbtr_fe (FE rotor, one controller and amplifier per
plane, stacked on one clock in the reference) Gauss-Seidel at Ts/4 = 50 us: 0.13 dB, 0.57 deg, poles
0.075 % / 0.0007; its loop is UNSTABLE (third bending mode 470.3 Hz, zeta -0.0066, spectral radius 1.00389
per period in both models): the FRFs are formal there and the pole shifts the physical check
(orchestrator/coupling_check.py docstring), so the report must say so.

ship_rotor/SystemStructure.ssd is not here: its ship FMU has no linear model (refused with what to change,
tested in tests/reference/test_check_coupling.py); its periodic_base.ssd replaces the ship by prescribed base
motion.
"""

import json

import pytest

from orchestrator.cli import main

EXAMPLES = ["hmbtr", "hmbtr_fe", "hmbtr_modal", "onboard_rotor", "pmb_viscoelastic",
            "pmb_viscoelastic/Verification.ssd", "ship_rotor/periodic_base.ssd"]
UNSTABLE = {"hmbtr_fe": 470.3}  # examples whose declared loop is unstable: frequency [Hz] of the growing pole
ISSUE_TOLERANCES = ["--tolerance-db", "0.5", "--tolerance-deg", "3", "--fmin", "5", "--fmax", "1000",
                    "--pole-tolerance", "0.01", "--zeta-tolerance", "0.002"]


def _check(capsys, path):
    code = main(["check-coupling", str(path), "--no-search", "--json", *ISSUE_TOLERANCES])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def _failures(out) -> str:
    lines = [f"{c['input']} -> {c['output']}: {c['worst_db']:.3f} dB at {c['worst_db_hz']:.1f} Hz, "
             f"{c['worst_deg']:.2f} deg at {c['worst_deg_hz']:.1f} Hz" for c in out["channels"] if not c["passed"]]
    lines += [f"pole {p['reference_hz']:.1f} Hz zeta {p['reference_zeta']:.4f} -> {p['cosim_hz']:.1f} Hz zeta "
              f"{p['cosim_zeta']:.4f} ({100 * p['rel_frequency_shift']:.2f} %, {p['zeta_change']:+.4f})"
              for p in out["poles"] if not p["passed"]]
    return "; ".join(lines[:8]) + (f"; ... {len(lines) - 8} more" if len(lines) > 8 else "")


@pytest.mark.parametrize("example", EXAMPLES)
def test_declared_configuration_meets_the_issue_tolerances(built_examples, capsys, example):
    """Every component has an exact linear provider (none identified by co-simulation), and the declared
    scheme and step pass with the issue's tolerances."""
    out = _check(capsys, built_examples / example)
    assert out["channels"], "every example has an input -> output path"
    assert not out["identified_components"], f"{example}: {sorted(out['identified_components'])} identified"
    assert out["poles"], "every example has a complex pole between 5 Hz and 1 kHz"
    assert out["system_inputs"]["treatment"] == "held over the macro step"
    assert out["system_inputs"]["hold_s"] == out["step_size"]
    if example.startswith("hmbtr"):
        # y_* are the controller's pass-through ch_k.v, read after its step (first in the declared order).
        assert sorted(out["system_outputs"]["recorded_one_step_late"]) == ["y_DE_x", "y_NDE_x"]
    # An unstable loop is reported as such (its FRFs are formal), in both models; a stable one as stable.
    assert out["reference_stable"] == out["cosim_stable"] == (example not in UNSTABLE)
    if example in UNSTABLE:
        assert all(abs(p["frequency_hz"] - UNSTABLE[example]) < 1.0 for p in out["reference_growing_poles"])
        assert "UNSTABLE" in out["note"] and "pole shifts are the physical check" in out["note"]
        growing = [p for p in out["poles"] if p["reference_zeta"] < 0]
        assert growing and all(p["cosim_zeta"] < 0 for p in growing)
    else:
        assert out["note"] == "" and out["reference_growing_poles"] == []
    assert out["passed"], (f"{example} ({out['algorithm']}, h = {out['step_size']:g} s): worst "
                           f"{out['worst_db']:.3f} dB / {out['worst_deg']:.2f} deg, pole shift "
                           f"{100 * out['worst_pole_rel_shift']:.2f} % / zeta {out['worst_pole_zeta_change']:.4f}: "
                           + _failures(out))


def test_a_single_exact_fmu_has_no_coupling_error(built_examples, capsys):
    """onboard_rotor is one rotor FMU (exact state-transition stepping, inputs held over the step): there
    is no coupling at all, so the co-simulation must equal the reference to rounding on every channel.
    This holds only because the reference holds the inputs as the master does and samples the outputs at
    the communication points (the continuous output's fundamental differs by up to 1.3 dB near the
    rotor's antiresonances at this step, 244 us)."""
    out = _check(capsys, built_examples / "onboard_rotor")
    assert len(out["channels"]) >= 12
    assert out["worst_db"] < 1e-6 and out["worst_deg"] < 1e-5, (out["worst_db"], out["worst_deg"])


def test_pmb_needs_its_small_step_and_the_error_is_first_order(built_examples, capsys):
    """Why pmb_viscoelastic declares 2.5 us: Gauss-Seidel holds the ring forces over the structure's step, an
    O(h) error. At 20 us (the run-up experiments' step) the 470 Hz stator mode (zeta 0.144) loses 0.011 in
    damping ratio -- the 14.4 -> 13.3 % that the exact discrete analysis of that scheme in
    docs/validation_notes/pmb_viscoelastic.md found independently -- and halving the step halves it."""
    path = built_examples / "pmb_viscoelastic"
    dz = {}
    for h in (2e-5, 1e-5):
        code = main(["check-coupling", str(path), "--step", repr(h), "--no-search", "--json", *ISSUE_TOLERANCES])
        captured = capsys.readouterr()
        assert code == 0, captured.err
        out = json.loads(captured.out)
        assert not out["passed"] and not out["identified_components"]
        worst = max(out["poles"], key=lambda p: abs(p["zeta_change"]))
        assert abs(worst["reference_hz"] - 470.0) < 5.0 and worst["reference_zeta"] == pytest.approx(0.144, abs=0.002)
        dz[h] = worst["zeta_change"]
    assert -0.012 < dz[2e-5] < -0.010  # validation note: 14.4 % -> 13.3 %
    assert dz[2e-5] / dz[1e-5] == pytest.approx(2.0, rel=0.05)
