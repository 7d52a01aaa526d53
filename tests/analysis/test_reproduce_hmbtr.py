"""``rotorcosim reproduce examples/hmbtr`` runs on the built examples and carries the control-design rows
beside the rotor rows; the control numbers are those of the analyses run directly."""

import json
import math

import numpy as np
from numpy.testing import assert_allclose

from orchestrator.cli import main


def test_reproduce_hmbtr_control_rows_equal_the_iso14839_command(built_examples, capsys):
    """The control-design rows carry the analyses' numbers beside the rotor rows (two runs of the file; the
    variant, reference and FE runs are checked below or in tests/rotor)."""
    only = ["--only", "control_designs", "--only", "appendix_b"]
    assert main(["reproduce", str(built_examples / "hmbtr"), *only, "--json"]) == 0
    rows = {r["quantity"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    siso = rows["peak sensitivity, SISO PID (max of DE, NDE)"]
    modal = rows["peak sensitivity, modal (max of DE, NDE)"]
    assert siso["seed"] == 4.06 and modal["seed"] == 1.65
    for r in (
        siso,
        modal,
        rows["peak NDE compliance reduction, modal vs SISO"],
        rows["unbalance displacement reduction at first bending (NDE AMB)"],
    ):
        assert isinstance(r["model"], float) and math.isfinite(r["model"]), r["quantity"]
    assert rows["ISO 14839-3 zone, SISO PID"]["model"] in "ABCD"
    assert rows["spectral radius per controller sample, modal (478 Hz notch)"]["model"] < 1.0
    assert rows["first bending mode (Appendix B model)"]["seed"] == 112.0  # merged rotor rows
    assert abs(rows["first bending mode (Appendix B model)"]["deviation_pct"]) < 1.0
    main(["iso14839", str(built_examples / "hmbtr"), "--json"])
    cmd = json.loads(capsys.readouterr().out)
    assert siso["model"] == max(c["peak"] for c in cmd["channels"])


def test_cosimulated_rows_agree_with_the_exact_sampled_data_reference(built_examples):
    """The co-simulated loop as declared (Gauss-Seidel at Ts/4) against the sampled-data reference, which uses
    none of the coupling code: peak sensitivities within 5 % (the coupling error at 50 us; SISO 0.5 %, modal
    3.5 % measured), the same zone, and with one sample of computation delay the same spectral radius per
    controller sample (the modal design unstable in both) to 1e-3."""
    from orchestrator.runners.hmbtr import run_reference, run_sensitivity

    ex = built_examples / "hmbtr"
    for system in (".", "../hmbtr_modal"):
        cos, ref = run_sensitivity(ex, system=system), run_reference(ex, system=system, points=1500)
        assert cos["stable"] and ref["stable"], system
        assert abs(cos["peak_max"] / ref["peak_max"] - 1) < 0.05, (system, cos["peak_max"], ref["peak_max"])
        assert cos["zone"] == ref["zone"], system
    delay = {"controller.computation_delay": 1}
    cos = run_sensitivity(ex, system="../hmbtr_modal", overrides=delay)
    ref = run_reference(ex, system="../hmbtr_modal", overrides=delay, points=200)
    assert cos["spectral_radius"] > 1.0 and ref["spectral_radius"] > 1.0
    assert abs(cos["spectral_radius"] - ref["spectral_radius"]) < 1e-3


def test_magnetic_circuit_variant_is_the_earlier_gain_reading(built_examples):
    """``gains = "magnetic circuit"`` sets the actuator (and a modal law's k_x compensation) to eqs. 19-20 of
    the amplifier's own parameters: 0.997 lbf/A and -15.8 lbf/in with the project's estimated pole area
    (docs/validation_notes/hmbtr_timing.md). With one sample of computation delay that reading is unstable
    while the declared Table 8 reading is not."""
    import json as _json

    from orchestrator.runners.hmbtr import run_sensitivity, variant_overrides

    ex = built_examples / "hmbtr"
    ov = variant_overrides(ex / "../hmbtr_modal", gains="magnetic circuit")
    lbf, inch = 4.4482216152605, 0.0254
    assert_allclose(ov["amplifier.current_gain"], 0.997 * lbf, rtol=2e-3)
    assert_allclose(ov["amplifier.position_stiffness"], -15.8 * lbf / inch, rtol=2e-3)
    comp = _json.loads(ov["controller.law"])["kx_compensation"]
    assert (comp["k_i"], comp["k_x"]) == (ov["amplifier.current_gain"], ov["amplifier.position_stiffness"])
    delay = {"controller.computation_delay": 1}
    assert run_sensitivity(ex, gains="magnetic circuit", overrides=delay)["spectral_radius"] > 1.0
    assert run_sensitivity(ex, overrides=delay)["spectral_radius"] < 1.0


def test_continuous_design_model_is_the_limit_of_the_sampled_loop(built_examples):
    """The delay-free continuous model of the evidence rows is built from the same parameters as the
    analytic loop: with the communication step and controller period shrunk to 10 us the sampled loop's
    sensitivity converges to it (within 5 % up to 50 Hz). The modal example at its declared, faithfully timed
    configuration (200 us controller, 50 us step) is also within 5 % below 50 Hz but not equal: the sampled
    loop keeps the DAC hold's half-sample delay (1.8 degrees at 50 Hz). (Under the co-simulation's old
    timing, about 1.5 samples of loop delay, it differed by more than 20 %.)"""
    from orchestrator.analysis import analytic_sensitivity, system_loop
    from orchestrator.runners.hmbtr import continuous_sensitivity

    f = np.array([1.0, 5.0, 10.0, 20.0, 50.0])
    for system in ("hmbtr", "hmbtr_modal"):
        _, S_c, poles = continuous_sensitivity(built_examples / "hmbtr", system=f"../{system}", frequency_hz=f)
        S_c = np.diagonal(S_c, axis1=1, axis2=2)
        fine = system_loop(built_examples / system, step_size=1e-5, overrides={"controller.sample_period": 1e-5})
        assert poles.real.max() < 0
        assert_allclose(analytic_sensitivity(fine, frequency_hz=f).S, S_c, rtol=0.05)
    coarse = analytic_sensitivity(system_loop(built_examples / "hmbtr_modal"), frequency_hz=f).S
    assert 0.005 * np.abs(S_c).max() < np.abs(coarse - S_c).max() < 0.05 * np.abs(S_c).max()
