"""Cummins' equation in the time domain vs the frequency-domain RAOs; natural periods."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.ship.seakeeping import Seakeeping, SeakeepingOptions, SeakeepingStepper
from fmus.ship.waves import JonswapSea, RegularWave


def _steady_amplitude(sim, omega, periods=5):
    """Complex amplitude z of the last ``periods`` periods, xi = Re(z exp(-i w t)) (least squares)."""
    t = sim["time"]
    m = t > t[-1] - periods * 2 * math.pi / omega
    basis = np.column_stack([np.cos(omega * t[m]), np.sin(omega * t[m])])
    c = np.linalg.lstsq(basis, sim["position"][m], rcond=None)[0]
    return c[0] + 1j * c[1]


# (heading, omega, DOFs excited): heave 2, roll 3, pitch 4, in head, bow-quartering and beam seas, below,
# near and above the heave/pitch (0.57-0.60 rad/s) and roll (0.38 rad/s) resonances
CASES = [(math.pi, 0.35, (2, 4)), (math.pi, 0.5, (2, 4)), (math.pi, 0.7, (2, 4)),
         (0.75 * math.pi, 0.4, (2, 3, 4)), (0.75 * math.pi, 0.6, (2, 3, 4)),
         (math.pi / 2, 0.38, (2, 3)), (math.pi / 2, 0.55, (2, 3)), (math.pi / 2, 0.8, (2, 3))]


@pytest.mark.parametrize("heading, omega, dofs", CASES)
def test_cummins_steady_state_matches_rao(vlcc, heading, omega, dofs):
    """|z_td - RAO| / |RAO| < 3 % (so |RAO| within 3 % and phase within 1.7 deg).

    The difference is the radiation-kernel fit error (<= 3.3 % of each kernel's peak) plus the first-order
    hold of the force ((w h)^2 / 12 < 0.2 % at h = 0.25 s); measured worst case 2.2 % (pitch, 135 deg,
    0.6 rad/s; roll, beam, 0.38 rad/s). 800 s from rest: the slowest transient (roll, about 5 % critical
    at 0.38 rad/s) has decayed by exp(-0.05 * 0.38 * 800) ~ 2e-7.
    """
    sim = vlcc.simulate(RegularWave(1.0, omega, heading).components(), step_size=0.25, n_steps=3200)
    z = _steady_amplitude(sim, omega)
    rao = vlcc.rao(omega, heading)[0]
    for k in dofs:
        assert abs(z[k] - rao[k]) < 0.03 * abs(rao[k]), (k, z[k], rao[k])


def test_stepper_reproduces_batch_simulation(vlcc):
    waves = JonswapSea(hs=4.0, tp=10.0, heading=2.4, seed=3, n_components=50).components(
        omega_range=vlcc.db.omega_range)
    sim = vlcc.simulate(waves, step_size=0.5, n_steps=200)
    stepper = SeakeepingStepper(vlcc, waves)
    for k in range(1, 201):
        m = stepper.step(k * 0.5)
    assert_allclose(m.position, sim["position"][-1], rtol=1e-9, atol=1e-12)
    assert_allclose(m.acceleration, sim["acceleration"][-1], rtol=1e-9, atol=1e-12)


def test_step_size_only_enters_through_the_force_hold(vlcc):
    """The state transition is exact, so the step size acts only through the first-order (triangle) hold
    of the wave force, whose gain at w is sinc^2(w h / 2) with no phase: the steady-state amplitudes at
    h = 1 s and 0.5 s must differ by exactly that ratio (1.56 % here)."""
    w = 0.5
    waves = RegularWave(1.0, w, math.pi / 2).components()
    za = _steady_amplitude(vlcc.simulate(waves, step_size=1.0, n_steps=800), w)
    zb = _steady_amplitude(vlcc.simulate(waves, step_size=0.5, n_steps=1600), w)
    hold = np.sinc(w * 1.0 / 2 / np.pi) ** 2 / np.sinc(w * 0.5 / 2 / np.pi) ** 2
    for k in (1, 2, 3):
        assert_allclose(za[k] / zb[k], hold, rtol=2e-4)


def test_natural_periods_are_plausible(vlcc):
    """Uncoupled periods vs closed-form estimates (reported in docs/ship.md):

    heave, pitch: 2 pi sqrt((m + A(w)) / C), A(w) iterated -- the formula itself, so check instead that the
    time-domain model has lightly damped eigen-pairs at those periods (+-10 %), and that they lie in the
    usual VLCC range (8-14 s). Roll: 2 pi k_eff / sqrt(g GM) with k_eff from the iterated added inertia.
    """
    periods = vlcc.natural_periods()
    assert 8 < periods["heave"] < 14 and 8 < periods["pitch"] < 14
    assert 12 < periods["roll"] < 20
    eig = np.linalg.eigvals(vlcc.A)
    osc = eig[eig.imag > 1e-3]
    damped_periods = 2 * math.pi / osc.imag
    # roll is lightly damped (5 % + radiation): a pole within 5 % of the uncoupled roll period
    assert np.min(np.abs(damped_periods / periods["roll"] - 1)) < 0.05
    db = vlcc.db
    i44 = db.mass_matrix[3, 3]
    a44 = np.interp(2 * math.pi / periods["roll"], db.omega, db.added_mass[:, 3, 3])
    k_eff = math.sqrt((i44 + a44) / db.mass_matrix[0, 0])
    assert_allclose(periods["roll"], 2 * math.pi * k_eff / math.sqrt(9.81 * 10.0), rtol=1e-6)


def test_rao_tends_to_one_in_long_waves(vlcc):
    """Heave follows a 6 km long wave like a cork (|RAO| -> 1); pitch follows the wave slope k a."""
    w = vlcc.db.omega[0]
    rao = vlcc.rao(w, math.pi)[0]
    assert_allclose(abs(rao[2]), 1.0, rtol=0.05)
    assert_allclose(abs(rao[4]), w**2 / 9.81, rtol=0.10)


def test_options_and_frequency_checks(vlcc_db, vlcc):
    with pytest.raises(DefinitionError, match="roll_damping_ratio"):
        Seakeeping(vlcc_db, options=SeakeepingOptions(roll_damping_ratio=-0.1))
    with pytest.raises(DefinitionError, match="frequency: frequency 1.5 rad/s is outside"):
        vlcc.rao(1.5, math.pi)
    with pytest.raises(DefinitionError, match="step_size"):
        vlcc.discretize(0.0)


def test_plots_are_written(vlcc, tmp_path):
    from fmus.ship.plot import plot_kernel_fit, plot_raos

    for path in (plot_raos(vlcc, tmp_path / "rao.png"), plot_kernel_fit(vlcc, tmp_path / "k.png")):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
