"""The cached VLCC database: file round trip, symmetries, hydrostatics and range checks."""

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.ship.hydrodb import MIRROR_SIGN, load_hydrodb, save_hydrodb


def test_database_file_is_small_and_complete(vlcc_db, hydro_dir):
    assert (hydro_dir / "vlcc_hydrodb.nc").stat().st_size < 2 * 1024**2
    assert vlcc_db.added_mass.shape == (vlcc_db.omega.size, 6, 6)
    assert vlcc_db.excitation.shape == (vlcc_db.omega.size, vlcc_db.headings.size, 6)
    assert vlcc_db.headings[0] == 0.0 and math.isclose(vlcc_db.headings[-1], math.pi)


def test_round_trip_is_exact(vlcc_db, tmp_path):
    back = load_hydrodb(save_hydrodb(vlcc_db, tmp_path / "db.nc"))
    for name in ("omega", "headings", "added_mass", "radiation_damping", "added_mass_inf", "excitation",
                 "mass_matrix", "hydrostatic_stiffness", "centre_of_gravity"):
        assert_allclose(getattr(back, name), getattr(vlcc_db, name), rtol=0, atol=0)


def test_bem_heave_stiffness_is_rho_g_awp(vlcc_db):
    a_wp = 0.875 * 350 * 58
    assert_allclose(vlcc_db.hydrostatic_stiffness_bem[2, 2], 1025 * 9.81 * a_wp, rtol=1e-9)
    assert_allclose(vlcc_db.hydrostatic_stiffness[2, 2], 1025 * 9.81 * a_wp, rtol=1e-12)


def test_added_mass_and_damping_are_symmetric_and_damping_positive(vlcc_db):
    """Reciprocity (A_ij = A_ji, B_ij = B_ji): the BEM does not enforce it, so it measures the discretisation
    error. Worst pair is sway-roll: 5 % (A) and 9.5 % (B) of sqrt(X_ii X_jj) on this 936-panel mesh."""
    a, b = vlcc_db.added_mass, vlcc_db.radiation_damping
    scale_a = np.sqrt(np.einsum("kii,kjj->kij", np.abs(a), np.abs(a)))
    scale_b = np.sqrt(np.einsum("kii,kjj->kij", np.abs(b), np.abs(b))) + 1e-30
    assert np.max(np.abs(a - a.transpose(0, 2, 1)) / scale_a) < 0.06
    assert np.max(np.abs(b - b.transpose(0, 2, 1)) / scale_b) < 0.10
    assert np.all(np.diagonal(b, axis1=1, axis2=2) > -1e-6 * np.max(np.abs(b)))


def test_head_seas_excite_no_lateral_motion(vlcc_db):
    x_head = vlcc_db.excitation_force(0.5, math.pi)[0]
    x_beam = vlcc_db.excitation_force(0.5, math.pi / 2)[0]
    assert np.all(np.abs(x_head[[1, 3]]) < 1e-9 * np.abs(x_beam[[1, 3]]))
    # yaw vanishes in beam seas too (fore-aft symmetry): compare with the head-sea pitch moment
    assert abs(x_head[5]) < 1e-9 * abs(x_head[4])


def test_port_starboard_mirror_of_headings(vlcc_db):
    beta = math.radians(60)
    assert_allclose(vlcc_db.excitation_force(0.4, 2 * math.pi - beta),
                    vlcc_db.excitation_force(0.4, beta) * MIRROR_SIGN, rtol=1e-12)
    assert_allclose(vlcc_db.excitation_force(0.4, beta - 2 * math.pi), vlcc_db.excitation_force(0.4, beta),
                    rtol=1e-12)


def test_long_waves_heave_force_tends_to_hydrostatic(vlcc_db):
    """For wavelength >> ship length the heave force is the Froude-Krylov one, rho g A_wp per metre."""
    x3 = abs(vlcc_db.excitation_force(vlcc_db.omega[0], math.pi)[0, 2])
    # at 0.1 rad/s the wavelength is 6.2 km, 18 ship lengths: k L = 0.36 reduces it by ~1 %
    assert_allclose(x3, vlcc_db.hydrostatic_stiffness[2, 2], rtol=0.08)


@pytest.mark.parametrize("omega", [0.05, 1.5, float("nan")])
def test_frequency_outside_range_is_rejected(vlcc_db, omega):
    with pytest.raises(DefinitionError, match=r"vlcc_hydrodb.nc: frequency: frequency .* outside"):
        vlcc_db.coefficients(omega)


def test_non_finite_heading_is_rejected(vlcc_db):
    with pytest.raises(DefinitionError, match="heading: must be a finite number"):
        vlcc_db.excitation_force(0.5, float("nan"))


def test_missing_or_broken_file(tmp_path, vlcc_db):
    with pytest.raises(DefinitionError, match="not found"):
        load_hydrodb(tmp_path / "none.nc")
    (tmp_path / "junk.nc").write_text("not netcdf")
    with pytest.raises(DefinitionError, match="not a NetCDF 3"):
        load_hydrodb(tmp_path / "junk.nc")
    bad = replace(vlcc_db, omega=vlcc_db.omega[::-1].copy())
    with pytest.raises(DefinitionError, match="omega: needs at least two increasing"):
        load_hydrodb(save_hydrodb(bad, tmp_path / "bad.nc"))
