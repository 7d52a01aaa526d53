"""Hydrodynamic database of the hull: frequency-domain coefficients, their NetCDF file and interpolation.

Contents (ship frame and DOF order of :mod:`fmus.ship.hull`; moments about the centre of gravity):

- ``added_mass`` A(w) (n_w, 6, 6) [kg, kg m, kg m^2], ``radiation_damping`` B(w) (n_w, 6, 6) [kg/s, ...],
  ``added_mass_inf`` A_inf (6, 6);
- ``excitation`` X(w, beta) (n_w, n_beta, 6) complex [N/m, N m/m]: Froude-Krylov + diffraction force per
  metre of wave amplitude, for the incident wave elevation ``eta = Re(a exp(i(k (x cos beta + y sin beta)
  - w t)))`` (Capytaine's convention: time factor ``exp(-i w t)``, phase referred to the origin, ``beta`` the
  direction the waves travel *to*: 0 following seas, pi/2 from starboard to port, pi head seas);
- ``mass_matrix`` M (6, 6), ``hydrostatic_stiffness`` C (6, 6) from :mod:`fmus.ship.hull`, and the
  BEM's own ``hydrostatic_stiffness_bem`` for comparison.

Headings are stored on [0, pi]; the port-starboard symmetry of the hull gives the rest:
``X_j(2 pi - beta) = s_j X_j(beta)`` with ``s = (+1, -1, +1, -1, +1, -1)`` (sway, roll and yaw change sign).

The file is NetCDF 3 (classic) written and read with :mod:`scipy.io` only, so the FMU needs nothing beyond
numpy/scipy to read it; complex arrays are stored as ``*_re`` / ``*_im`` pairs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.io import netcdf_file

from fmus.errors import DefinitionError

MIRROR_SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


@dataclass(frozen=True)
class HydroDatabase:
    """Frequency-domain hydrodynamic data of one hull (see the module docstring for conventions).

    Attributes
    ----------
    omega : (n_w,) ndarray
        Wave frequencies [rad/s], increasing.
    headings : (n_beta,) ndarray
        Wave directions [rad] in [0, pi], increasing.
    added_mass, radiation_damping : (n_w, 6, 6) ndarray
    added_mass_inf : (6, 6) ndarray
    excitation : (n_w, n_beta, 6) complex ndarray
    mass_matrix, hydrostatic_stiffness, hydrostatic_stiffness_bem : (6, 6) ndarray
    centre_of_gravity : (3,) ndarray  [m]
    rho, g : float
    attrs : dict
        Provenance (hull particulars, mesh panels, BEM settings, Capytaine version).
    source : str
        File it was read from ("" if built in memory); named in error messages.
    """

    omega: np.ndarray
    headings: np.ndarray
    added_mass: np.ndarray
    radiation_damping: np.ndarray
    added_mass_inf: np.ndarray
    excitation: np.ndarray
    mass_matrix: np.ndarray
    hydrostatic_stiffness: np.ndarray
    hydrostatic_stiffness_bem: np.ndarray
    centre_of_gravity: np.ndarray
    rho: float
    g: float
    attrs: dict = field(default_factory=dict)
    source: str = ""

    @property
    def omega_range(self) -> tuple[float, float]:
        return float(self.omega[0]), float(self.omega[-1])

    def check_omega(self, omega, *, field_name: str = "frequency") -> np.ndarray:
        """Return ``omega`` as an array; raise :class:`DefinitionError` if any lies outside the database."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        lo, hi = self.omega_range
        bad = ~np.isfinite(w) | (w < lo * (1 - 1e-9)) | (w > hi * (1 + 1e-9))
        if np.any(bad):
            raise DefinitionError(self.source or None, field_name,
                                  f"frequency {w[bad][0]:.6g} rad/s is outside the hydrodynamic database "
                                  f"range [{lo:.4g}, {hi:.4g}] rad/s")
        return w

    def coefficients(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """Added mass and radiation damping at ``omega`` [rad/s] (linear interpolation).

        Returns
        -------
        A, B : (n, 6, 6) ndarray for n frequencies.
        """
        w = self.check_omega(omega)
        a = _interp_rows(w, self.omega, self.added_mass)
        b = _interp_rows(w, self.omega, self.radiation_damping)
        return a, b

    def excitation_force(self, omega, heading: float) -> np.ndarray:
        """Complex excitation per metre of wave amplitude at ``omega`` [rad/s] and ``heading`` [rad].

        Linear interpolation in frequency and in heading of the complex amplitudes (the phase is referred
        to midship, where it varies slowly with both). Returns (n, 6) complex.
        """
        w = self.check_omega(omega)
        beta = check_heading(heading, file=self.source or None)
        beta = math.remainder(beta, 2 * math.pi) % (2 * math.pi)   # [0, 2 pi)
        sign = np.ones(6)
        if beta > math.pi:
            beta, sign = 2 * math.pi - beta, MIRROR_SIGN
        x = self.excitation
        hb = self.headings
        j = int(np.clip(np.searchsorted(hb, beta) - 1, 0, hb.size - 2))
        t = (beta - hb[j]) / (hb[j + 1] - hb[j])
        xb = (1 - t) * x[:, j, :] + t * x[:, j + 1, :]
        return _interp_rows(w, self.omega, xb) * sign


def check_heading(heading, *, file=None, field_name: str = "heading") -> float:
    """Return the heading [rad] as a float; :class:`DefinitionError` if it is not a finite number."""
    try:
        value = float(heading)
    except (TypeError, ValueError) as exc:
        raise DefinitionError(file, field_name, f"must be a finite number [rad], got {heading!r}") from exc
    if not math.isfinite(value):
        raise DefinitionError(file, field_name, f"must be a finite number [rad], got {heading!r}")
    return value


def _interp_rows(w: np.ndarray, grid: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation along axis 0 of ``values`` (n_grid, ...) at ``w`` (n,)."""
    flat = values.reshape(values.shape[0], -1)
    if np.iscomplexobj(flat):
        out = np.stack([np.interp(w, grid, c.real) + 1j * np.interp(w, grid, c.imag) for c in flat.T], -1)
    else:
        out = np.stack([np.interp(w, grid, c) for c in flat.T], -1)
    return out.reshape((w.size,) + values.shape[1:])


_REAL_VARS = {
    "added_mass": ("omega", "dof_i", "dof_j"),
    "radiation_damping": ("omega", "dof_i", "dof_j"),
    "added_mass_inf": ("dof_i", "dof_j"),
    "mass_matrix": ("dof_i", "dof_j"),
    "hydrostatic_stiffness": ("dof_i", "dof_j"),
    "hydrostatic_stiffness_bem": ("dof_i", "dof_j"),
    "centre_of_gravity": ("xyz",),
}
_UNITS = {"omega": "rad/s", "heading": "rad", "centre_of_gravity": "m",
          "excitation_re": "N/m (moments N m/m)", "excitation_im": "N/m (moments N m/m)"}


def save_hydrodb(db: HydroDatabase, path) -> Path:
    """Write the database to a NetCDF 3 file at ``path``; returns the path.

    Written to a temporary file first and renamed, so a failure never leaves a half-written database.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    with netcdf_file(tmp, "w", version=2) as nc:
        nc.createDimension("omega", db.omega.size)
        nc.createDimension("heading", db.headings.size)
        nc.createDimension("dof_i", 6)
        nc.createDimension("dof_j", 6)
        nc.createDimension("xyz", 3)
        v = nc.createVariable("omega", "d", ("omega",))
        v[:] = db.omega
        v.units = "rad/s"
        v = nc.createVariable("heading", "d", ("heading",))
        v[:] = db.headings
        v.units = "rad"
        for name, dims in _REAL_VARS.items():
            v = nc.createVariable(name, "d", dims)
            v[:] = getattr(db, name)
        for part in ("re", "im"):
            v = nc.createVariable(f"excitation_{part}", "d", ("omega", "heading", "dof_i"))
            v[:] = getattr(db.excitation, "real" if part == "re" else "imag")
            v.units = _UNITS["excitation_re"]
        nc.createDimension("one", 1)
        for name in ("rho", "g"):   # double variables: attributes would be stored in single precision
            v = nc.createVariable(name, "d", ("one",))
            v[:] = float(getattr(db, name))
        nc.dof_names = "surge sway heave roll pitch yaw"
        nc.conventions = ("ship frame: x forward, y port, z up, origin midship on the waterline; moments "
                          "about the centre of gravity; time factor exp(-i omega t); heading = direction "
                          "the waves travel to (pi = head seas)")
        for key, value in db.attrs.items():
            setattr(nc, key, value if isinstance(value, (int, float)) else str(value))
    tmp.replace(path)
    return path


def load_hydrodb(path) -> HydroDatabase:
    """Read a database written by :func:`save_hydrodb`.

    Raises
    ------
    DefinitionError
        If the file is missing, not NetCDF, or lacks a variable (the message names it).
    """
    path = Path(path)
    if not path.is_file():
        raise DefinitionError(path, None, "hydrodynamic database file not found")
    try:
        nc = netcdf_file(path, "r", mmap=False)
    except (OSError, TypeError, ValueError) as exc:
        raise DefinitionError(path, None, f"not a NetCDF 3 hydrodynamic database: {exc}") from exc
    with nc:
        def var(name):
            if name not in nc.variables:
                raise DefinitionError(path, name, "variable missing from the hydrodynamic database")
            return np.array(nc.variables[name][:], dtype=float)

        data = {name: var(name) for name in _REAL_VARS}
        exc_force = var("excitation_re") + 1j * var("excitation_im")
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in nc._attributes.items()}
        omega, headings = var("omega"), var("heading")
        rho, g = float(var("rho")[0]), float(var("g")[0])
    if omega.size < 2 or np.any(np.diff(omega) <= 0):
        raise DefinitionError(path, "omega", "needs at least two increasing frequencies")
    if headings.size < 2 or np.any(np.diff(headings) <= 0) or headings[0] < 0 or headings[-1] > math.pi:
        raise DefinitionError(path, "heading", "needs at least two increasing headings within [0, pi]")
    return HydroDatabase(omega=omega, headings=headings, excitation=exc_force, rho=rho, g=g, attrs=attrs,
                         source=str(path), **data)
