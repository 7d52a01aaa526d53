"""examples/hmbtr_fe: the HMBTR closed loop with the FE rotor (issue 14 item 4). It builds, its loop under
the system's own faithful timing is reported stable or not, and the compliance at the test article is
computed where the loop is stable (a stated damping variant)."""

from pathlib import Path

import numpy as np
import pytest

from fmus.rotor import load_rotor, modes
from orchestrator.runners import get_runner

ROOT = Path(__file__).resolve().parents[2]


def test_fe_rotor_is_the_free_free_build_with_full_stacks():
    res = modes(load_rotor(ROOT / "examples/hmbtr_fe/rotor.toml").model(), 0.0)
    assert res.n_rigid == 4  # free-free, both planes
    f = res.frequency_hz[::2][:3]  # the two planes of each repeated root
    # Table 6 free-free 111.9 / 244.7 / 477.9 Hz: -2.3 / -17 / -1.8 % (docs/validation_notes/fe_updating.md)
    assert 100 * (f / np.array([111.9, 244.7, 477.9]) - 1) == pytest.approx([-2.3, -17.0, -1.8], abs=0.3)
    assert res.damping_ratio[::2][2] == pytest.approx(0.01, rel=1e-3)  # 1 % at the third bending mode


def test_fe_loop_is_unstable_at_the_third_bending_mode_and_stable_with_more_damping(native_examples):
    run = get_runner("hmbtr_fe_compliance")
    shipped = run(native_examples / "hmbtr_fe")
    fe = shipped["fe"]
    # the sampled SISO loop destabilizes the 469 Hz third bending mode (1 % structural damping)
    assert not fe["stable"] and fe["spectral_radius_per_step"] > 1.0
    assert fe["dominant_pole_hz"] == pytest.approx(shipped["third_bending_hz"], rel=0.01)
    assert -0.02 < fe["dominant_pole_damping"] < 0.0
    assert shipped["appendix_b"]["stable"]  # the Appendix B model with the same controller is stable
    ab_peak = shipped["appendix_b"]["compliance_peak_um_per_n"]
    assert 1.0 < ab_peak < 100.0
    variant = run(native_examples / "hmbtr_fe", third_mode_damping=0.02)
    assert variant["third_bending_damping"] == pytest.approx(0.02, rel=1e-3)
    assert variant["fe"]["stable"]
    ta = variant["fe"]["force_test_article"]["compliance_peak_um_per_n"]
    assert all(np.isfinite(v) and v > 0 for v in ta.values())
    # first bending resonance at AMB_NDE near the FE rotor's 109 Hz (the closed loop moves it slightly)
    nde = variant["fe"]["force_AMB_NDE"]["compliance_peak_frequency_hz"]["AMB_NDE"]
    assert nde == pytest.approx(109.4, rel=0.05)
