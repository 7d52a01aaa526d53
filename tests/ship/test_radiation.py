"""Rational fit of the radiation retardation kernel."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.ship.radiation import fit_kernel, fit_radiation, kernel_frequency_response


def test_fit_recovers_a_known_rational_kernel():
    """K(s) = 3 s (s + 0.4) / ((s^2 + 0.3 s + 0.25)(s + 0.8)) sampled on 0.1-1.5 rad/s: an order-3 fit is
    exact, so the poles come back to round-off."""
    w = np.linspace(0.1, 1.5, 60)
    s = 1j * w
    k = 3 * s * (s + 0.4) / ((s**2 + 0.3 * s + 0.25) * (s + 0.8))
    fit = fit_kernel(w, k, orders=(3,), tolerance=1e-12)
    assert fit.relative_error < 1e-8
    poles = np.sort_complex(np.linalg.eigvals(fit.A))
    assert_allclose(poles, np.sort_complex(np.roots([1, 1.1, 0.49, 0.2])), rtol=1e-6)
    # and it extrapolates correctly outside the fitted band (same rational function)
    assert_allclose(fit.response(np.array([3.0, 0.02])), (3 * 3j * (3j + 0.4) / ((-9 + 0.9j + 0.25)
                    * (3j + 0.8)), 3 * 0.02j * (0.02j + 0.4) / ((-0.0004 + 0.006j + 0.25) * (0.02j + 0.8))),
                    rtol=1e-6)


def test_vlcc_kernel_fits_are_stable_and_within_four_percent(vlcc_db):
    rad = fit_radiation(vlcc_db.omega, vlcc_db.added_mass, vlcc_db.radiation_damping, vlcc_db.added_mass_inf)
    assert len(rad.fits) >= 10            # 6 diagonal terms (minus none) + surge-pitch, sway-roll pairs
    assert all(f.relative_error < 0.04 for f in rad.fits)
    assert np.max(np.linalg.eigvals(rad.A).real) < 0
    k = kernel_frequency_response(vlcc_db.omega, vlcc_db.added_mass, vlcc_db.radiation_damping,
                                  vlcc_db.added_mass_inf)
    kf = rad.response(vlcc_db.omega)
    for i in range(6):   # diagonal terms: max error relative to the peak
        assert np.max(np.abs(kf[:, i, i] - k[:, i, i])) < 0.04 * np.max(np.abs(k[:, i, i]))
