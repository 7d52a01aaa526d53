"""Master-curve plot: writes a PNG from a fit (the data shifted by the fitted a_T)."""

import numpy as np

from fmus.support.catalog import elastomer_shore_a20
from fmus.support.fit import fit_material
from fmus.support.isotherms import synthetic_isotherms
from fmus.support.plot import plot_master_curve


def test_master_curve_png(tmp_path):
    data = synthetic_isotherms(
        elastomer_shore_a20(), 273.15 + np.array([0.0, 25.0, 50.0]), [1.0, 10.0, 100.0]
    )
    fit = fit_material(data, glass_transition_temperature=213.15, n_terms=6)
    path = plot_master_curve(fit, tmp_path / "sub" / "master.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
