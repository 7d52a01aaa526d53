"""``rotorcosim hydrodb`` — recompute a ship's hydrodynamic database (Capytaine BEM) from its hull TOML."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError

DEFAULT_HULL = Path("examples/ship_rotor/hydro/hull.toml")
DEFAULT_OUT = Path("examples/ship_rotor/hydro/vlcc_hydrodb.nc")


def register(sub):
    p = sub.add_parser(
        "hydrodb",
        help="compute a hull's added mass, damping and wave excitation (BEM) and cache them as NetCDF",
    )
    p.add_argument("--hull", default=str(DEFAULT_HULL), help=f"hull definition TOML (default {DEFAULT_HULL})")
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"NetCDF file to write (default {DEFAULT_OUT})")
    p.add_argument("--n-jobs", type=int, default=1, help="parallel Capytaine jobs (needs joblib)")
    p.add_argument("--plot", metavar="DIR", help="also write rao.png and kernel_fit.png into DIR")
    p.set_defaults(func=run)
    return p


def _grid(bem: dict, file) -> tuple[np.ndarray, np.ndarray]:
    try:
        lo, hi, n = float(bem["omega_min"]), float(bem["omega_max"]), int(bem["n_omega"])
        headings = np.radians(np.asarray(bem["headings_deg"], dtype=float))
    except KeyError as exc:
        raise DefinitionError(file, f"bem.{exc.args[0]}", "missing") from exc
    except (TypeError, ValueError) as exc:
        raise DefinitionError(file, "bem", f"bad frequency grid or headings: {exc}") from exc
    if not (0 < lo < hi) or n < 2:
        raise DefinitionError(file, "bem.omega_min", "needs 0 < omega_min < omega_max and n_omega >= 2")
    return np.linspace(lo, hi, n), headings


def run(args) -> dict:
    from fmus.ship.bem import compute_hydrodb
    from fmus.ship.hull import load_hull_definition
    from fmus.ship.hydrodb import save_hydrodb

    particulars, resolution, bem = load_hull_definition(args.hull)
    omega, headings = _grid(bem, args.hull)
    db = compute_hydrodb(
        particulars, resolution, omega=omega, headings=headings, file=args.hull, n_jobs=args.n_jobs
    )
    out = save_hydrodb(db, args.out)
    size = out.stat().st_size
    plots = []
    if getattr(args, "plot", None):
        from fmus.ship.plot import plot_kernel_fit, plot_raos
        from fmus.ship.seakeeping import Seakeeping

        model = Seakeeping(db)
        folder = Path(args.plot)
        folder.mkdir(parents=True, exist_ok=True)
        plots = [str(plot_raos(model, folder / "rao.png")),
                 str(plot_kernel_fit(model, folder / "kernel_fit.png"))]
    return {
        "plots": plots,
        "path": str(out),
        "size_bytes": size,
        "n_omega": int(omega.size),
        "n_headings": int(headings.size),
        "omega_range_rad_s": [float(omega[0]), float(omega[-1])],
        "panels_hull": db.attrs["mesh_panels_hull"],
        "panels_lid": db.attrs["mesh_panels_lid"],
        "bem_seconds": db.attrs["bem_seconds"],
        "summary": (
            f"wrote {out} ({size / 1024:.0f} KiB): {omega.size} frequencies "
            f"{omega[0]:.3g}-{omega[-1]:.3g} rad/s x {headings.size} headings, "
            f"{db.attrs['mesh_panels_hull']} hull + {db.attrs['mesh_panels_lid']} lid panels, "
            f"{db.attrs['bem_seconds']} s"
        ),
    }
