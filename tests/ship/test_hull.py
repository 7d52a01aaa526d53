"""Hull geometry, closedness check and hydrostatics against hand calculations."""

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.ship.hull import (
    HullParticulars,
    HullSurface,
    MeshResolution,
    check_closed,
    enclosed_volume,
    full_hull_surface,
    hull_hydrostatics,
    hydrostatic_stiffness,
    load_hull_definition,
    validate_particulars,
)

VLCC = HullParticulars(length_pp=350.0, breadth=58.0, draft=10.4, block_coefficient=0.875, depth=30.0,
                       gm_transverse=10.0, roll_gyration_radius=20.3, pitch_gyration_radius=87.5,
                       yaw_gyration_radius=87.5)
COARSE = MeshResolution(n_midbody=4, n_end=5, n_bottom=2, n_side=2)


def test_closed_hull_volume_is_block_coefficient_times_box():
    """Wall-sided hull: enclosed volume (divergence theorem on the mesh) = C_B L B D exactly."""
    for res in (COARSE, MeshResolution()):
        s = full_hull_surface(VLCC, res)
        check_closed(s)
        assert_allclose(enclosed_volume(s), 0.875 * 350 * 58 * 30.0, rtol=1e-10)


def test_displacement_and_metacentric_height_by_hand():
    hs = hull_hydrostatics(VLCC, MeshResolution())
    assert_allclose(hs.displaced_volume, 0.875 * 350 * 58 * 10.4, rtol=1e-10)   # 184,730 m^3
    assert_allclose(hs.kb, 5.2)
    # BM_T of an elliptic-ended box lies between the box value B^2/(12 T) * (1) scaled by C_B and that of
    # the box: I_T(box) = L B^3/12 -> BM = B^2/(12 T C_B) = 30.8 m; the ends carry less inertia.
    assert 0.6 * 58**2 / (12 * 10.4 * 0.875) < hs.bm_transverse < 58**2 / (12 * 10.4 * 0.875)
    assert_allclose(hs.kb + hs.bm_transverse - hs.kg, 10.0, rtol=1e-12)


def test_heave_stiffness_is_rho_g_waterplane_area_in_capytaine():
    """Capytaine's hydrostatics of the immersed mesh vs rho g A_wp with A_wp = C_B L B by hand."""
    from fmus.ship.bem import floating_body

    body = floating_body(VLCC, COARSE, lid=False)
    c = body.compute_hydrostatic_stiffness(rho=1025.0, g=9.81)
    a_wp = 0.875 * 350 * 58                                   # 17,762.5 m^2
    assert_allclose(float(c.sel(influenced_dof="Heave", radiating_dof="Heave")), 1025 * 9.81 * a_wp,
                    rtol=1e-9)
    assert_allclose(float(c.sel(influenced_dof="Heave", radiating_dof="Heave")),
                    hydrostatic_stiffness(VLCC, hull_hydrostatics(VLCC, COARSE))[2, 2], rtol=1e-9)
    # Roll: Capytaine integrates y^2 over the bottom with one point per panel; for n equal panels across a
    # half-breadth this midpoint rule under-estimates I_T by 1/(4 n^2), i.e. C44 = rho g V GM by
    # (BM_T / GM_T) / (4 n^2) -- 15 % on this coarse mesh. Ours is exact for the polygon.
    hs = hull_hydrostatics(VLCC, COARSE)
    c44 = float(c.sel(influenced_dof="Roll", radiating_dof="Roll"))
    expected = 1025 * 9.81 * hs.displaced_volume * (10.0 - hs.bm_transverse / (4 * COARSE.n_bottom**2))
    assert_allclose(c44, expected, rtol=0.01)


def _drop_face(s: HullSurface, k: int) -> HullSurface:
    return HullSurface(s.vertices, s.faces[:k] + s.faces[k + 1:])


def test_open_hull_mesh_is_rejected():
    s = full_hull_surface(VLCC, COARSE)
    with pytest.raises(DefinitionError, match="mesh: hull mesh is not closed"):
        check_closed(_drop_face(s, 7))


def test_flipped_face_and_inward_normals_are_rejected():
    s = full_hull_surface(VLCC, COARSE)
    flipped = HullSurface(s.vertices, (s.faces[0][::-1],) + s.faces[1:])
    with pytest.raises(DefinitionError, match="not consistently oriented"):
        check_closed(flipped)
    inward = HullSurface(s.vertices, tuple(f[::-1] for f in s.faces))
    with pytest.raises(DefinitionError, match="inwards"):
        check_closed(inward)


def test_bem_body_refuses_open_mesh(monkeypatch):
    import fmus.ship.bem as bem

    monkeypatch.setattr(bem, "full_hull_surface", lambda p, r: _drop_face(full_hull_surface(p, r), 3))
    with pytest.raises(DefinitionError, match="hull.toml: mesh: hull mesh is not closed"):
        bem.floating_body(VLCC, COARSE, file="hull.toml")


@pytest.mark.parametrize("field, value", [("block_coefficient", 0.7), ("block_coefficient", 1.0),
                                           ("draft", -1.0), ("depth", 5.0), ("gm_transverse", 0.0)])
def test_bad_particulars_name_the_field(field, value):
    with pytest.raises(DefinitionError, match=field):
        validate_particulars(replace(VLCC, **{field: value}))


def test_example_hull_definition_reads_soni_table_i(tmp_path, hydro_dir):
    p, res, bem = load_hull_definition(hydro_dir / "hull.toml")
    assert (p.length_pp, p.breadth, p.draft, p.block_coefficient) == (350.0, 58.0, 10.4, 0.875)
    assert bem["omega_max"] > bem["omega_min"]
    bad = tmp_path / "hull.toml"
    bad.write_text((hydro_dir / "hull.toml").read_text().replace("draft = 10.4", "draft = nan"))
    with pytest.raises(DefinitionError, match=r"hull.toml: hull.draft: must be a finite number"):
        load_hull_definition(bad)
    assert math.isclose(p.rho, 1025.0)
    assert np.isfinite(res.n_end)
