"""Boundary-element computation of the hull's hydrodynamic database with Capytaine (3.0 API).

Used once, offline, by ``rotorcosim hydrodb``; nothing at simulation time imports this module (the FMU
reads the cached NetCDF through :mod:`fmus.ship.hydrodb`).

Settings and why:

- the quarter mesh of :mod:`fmus.ship.hull` is wrapped in two nested ``ReflectionSymmetricMesh`` (``xOz``
  then ``yOz``), which lets Capytaine solve four quarter-size systems instead of one full one;
- an internal lid at :meth:`lowest_lid_position` (Capytaine's own estimate for the highest frequency
  computed) removes the irregular frequencies, the first of which lies near 1 rad/s for a 350 m x 58 m
  waterplane, i.e. inside the wave band;
- the *direct* boundary integral equation (potential on the panels): on this coarse mesh it keeps the
  reciprocity A_ij = A_ji, B_ij = B_ji of the sway-roll and surge-pitch couplings within a few per cent,
  where the default indirect (source) method was off by 30-100 %;
- infinite water depth, rigid-body DOFs rotating about the centre of gravity;
- A_inf from the ``omega = inf`` radiation problems (Rankine kernel with the ``phi = 0`` free surface).
"""

from __future__ import annotations

import time

import numpy as np

from fmus.errors import DefinitionError
from fmus.ship.hull import (
    DOF_NAMES,
    HullParticulars,
    MeshResolution,
    check_closed,
    full_hull_surface,
    hull_hydrostatics,
    hydrostatic_stiffness,
    quarter_hull_surface,
    rigid_body_mass_matrix,
)
from fmus.ship.hydrodb import HydroDatabase

_CPT_DOFS = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")


def floating_body(p: HullParticulars, res: MeshResolution, *, omega_max: float | None = None,
                  lid: bool = True, file=None):
    """Capytaine ``FloatingBody`` of the immersed hull with its 6 rigid DOFs about the centre of gravity.

    The closed hull surface is checked first (:func:`fmus.ship.hull.check_closed`); then the quarter mesh is
    mirrored by symmetry and clipped at the free surface. ``omega_max`` [rad/s] places the lid.
    """
    import capytaine as cpt

    check_closed(full_hull_surface(p, res), file=file, field="mesh")
    q = quarter_hull_surface(p, res)
    quarter = cpt.Mesh(q.vertices, [list(f) for f in q.faces], name="hull_quarter", auto_check=False)
    mesh = cpt.ReflectionSymmetricMesh(cpt.ReflectionSymmetricMesh(quarter, plane="xOz"), plane="yOz")
    mesh = mesh.immersed_part()
    hs = hull_hydrostatics(p, res)
    lid_mesh = None
    if lid:
        with np.errstate(invalid="ignore"):
            z_lid = mesh.lowest_lid_position(omega_max, g=p.g) if omega_max else np.nan
        # NaN: no irregular frequency below omega_max whatever the lid depth; any lid position then works
        z_lid = -0.5 * p.draft if not np.isfinite(z_lid) else max(z_lid, -0.9 * p.draft)
        lid_mesh = mesh.generate_lid(z=z_lid)
    return cpt.FloatingBody(mesh=mesh, lid_mesh=lid_mesh,
                            dofs=cpt.rigid_body_dofs(rotation_center=hs.centre_of_gravity),
                            center_of_mass=hs.centre_of_gravity, mass=hs.mass, name="hull")


def _squeeze(ds, dims):
    """Drop the single-valued dimensions among ``dims`` that Capytaine kept."""
    present = [d for d in dims if d in ds.dims]
    return ds.squeeze(present, drop=True) if present else ds


def _matrix(ds_var, rad="radiating_dof", inf="influenced_dof") -> np.ndarray:
    """(..., 6, 6) array ordered (influenced i, radiating j) in our DOF order."""
    da = ds_var.sel({rad: list(_CPT_DOFS), inf: list(_CPT_DOFS)}).transpose(..., inf, rad)
    return np.asarray(da.values)


def compute_hydrodb(p: HullParticulars, res: MeshResolution, *, omega, headings, file=None,
                    n_jobs: int = 1, progress_bar: bool = False) -> HydroDatabase:
    """Run the radiation and diffraction problems and assemble a :class:`HydroDatabase`.

    Parameters
    ----------
    p, res : hull particulars and mesh resolution.
    omega : (n_w,) array_like
        Wave frequencies [rad/s], positive and increasing.
    headings : (n_beta,) array_like
        Wave directions [rad] within [0, pi] (the rest follows by symmetry).
    n_jobs : int, optional
        Parallel jobs passed to Capytaine (joblib, if installed).
    """
    import capytaine as cpt
    import xarray as xr

    omega = np.asarray(omega, dtype=float)
    headings = np.asarray(headings, dtype=float)
    if omega.size < 2 or np.any(omega <= 0) or np.any(np.diff(omega) <= 0):
        raise DefinitionError(file, "bem.omega", "needs >= 2 positive increasing frequencies [rad/s]")
    if headings.size < 2 or headings[0] < 0 or headings[-1] > np.pi or np.any(np.diff(headings) <= 0):
        raise DefinitionError(file, "bem.headings_deg", "needs >= 2 increasing headings within [0, 180] deg")
    t0 = time.perf_counter()
    body = floating_body(p, res, omega_max=float(omega[-1]), file=file)
    solver = cpt.BEMSolver(method="direct")
    common = {"radiating_dof": list(body.dofs), "water_depth": [np.inf], "rho": [p.rho], "g": [p.g]}
    test = xr.Dataset(coords={"omega": omega, "wave_direction": headings, **common})
    ds = solver.fill_dataset(test, body, n_jobs=n_jobs, progress_bar=progress_bar)
    ds = _squeeze(ds, ("water_depth", "rho", "g"))
    ds_inf = _squeeze(solver.fill_dataset(xr.Dataset(coords={"omega": [np.inf], **common}), body, n_jobs=1,
                                          progress_bar=False), ("water_depth", "rho", "g", "omega"))
    added = _matrix(ds["added_mass"].transpose("omega", ...))
    damping = _matrix(ds["radiation_damping"].transpose("omega", ...))
    a_inf = _matrix(ds_inf["added_mass"])
    exc = (ds["diffraction_force"] + ds["Froude_Krylov_force"]).sel(influenced_dof=list(_CPT_DOFS))
    exc = np.asarray(exc.transpose("omega", "wave_direction", "influenced_dof").values)
    hs = hull_hydrostatics(p, res)
    c_bem = np.asarray(body.immersed_part().compute_hydrostatic_stiffness(rho=p.rho, g=p.g)
                       .sel(influenced_dof=list(_CPT_DOFS), radiating_dof=list(_CPT_DOFS)).values)
    attrs = {
        "title": "rotorcosim ship hydrodynamic database",
        "hull": (f"L_pp={p.length_pp} m, B={p.breadth} m, T={p.draft} m, C_B={p.block_coefficient}, "
                 f"D={p.depth} m, GM_T={p.gm_transverse} m"),
        "mesh_panels_hull": int(body.mesh.nb_faces),
        "mesh_panels_lid": int(body.lid_mesh.nb_faces) if body.lid_mesh is not None else 0,
        "mesh_resolution": (f"n_midbody={res.n_midbody} n_end={res.n_end} n_bottom={res.n_bottom} "
                            f"n_side={res.n_side} (quarter hull)"),
        "capytaine_version": cpt.__version__,
        "bem_method": "direct, lid for irregular frequencies, infinite depth",
        "bem_seconds": round(time.perf_counter() - t0, 1),
        "dof_order": " ".join(DOF_NAMES),
    }
    return HydroDatabase(
        omega=omega, headings=headings, added_mass=added, radiation_damping=damping, added_mass_inf=a_inf,
        excitation=exc, mass_matrix=rigid_body_mass_matrix(p, hs),
        hydrostatic_stiffness=hydrostatic_stiffness(p, hs), hydrostatic_stiffness_bem=c_bem,
        centre_of_gravity=hs.centre_of_gravity, rho=p.rho, g=p.g, attrs=attrs)
