"""``rotorcosim fit-material ISOTHERMS.csv --out MATERIAL.toml``: Prony series + shift law from isotherms.

The CSV format is in :mod:`fmus.support.isotherms` (columns ``temperature_c, frequency_hz,
storage_modulus_pa, loss_factor``), the material TOML format in :mod:`fmus.support.material`, the method in
:mod:`fmus.support.fit`; user documentation in docs/support.md.
"""

from __future__ import annotations

from pathlib import Path

from fmus.errors import DefinitionError


def register(sub):
    p = sub.add_parser(
        "fit-material",
        help="fit a generalized Maxwell (Prony) material with temperature shift to DMTA isotherms",
        description="Fit Prony terms and WLF/Arrhenius shift constants to DMTA isotherms "
        "(CSV columns temperature_c, frequency_hz, storage_modulus_pa, loss_factor) "
        "and write a material TOML file.",
    )
    p.add_argument("isotherms", help="isotherm CSV file")
    p.add_argument("--out", required=True, help="material TOML file to write")
    p.add_argument("--plot", metavar="MASTER.png", help="write the master-curve plot to this PNG file")
    p.add_argument(
        "--n-terms",
        type=int,
        default=None,
        help="number of Maxwell terms (default: one per decade of reduced frequency)",
    )
    p.add_argument(
        "--law",
        choices=("wlf", "arrhenius", "free"),
        default="wlf",
        help="shift law (default wlf); 'free' fits one shift factor per isotherm (an isotherm must lie at "
        "the reference temperature) and writes a WLF law through them",
    )
    p.add_argument(
        "--reference-temperature-c",
        type=float,
        default=25.0,
        help="reference temperature of the master curve [degC] (default 25)",
    )
    p.add_argument(
        "--glass-transition-c",
        type=float,
        default=-70.0,
        help="glass transition temperature [degC] for the kinetic factor T/T_ref (default -70, "
        "typical of butyl; matters only for isotherms below it)",
    )
    p.add_argument(
        "--no-kinetic-factor",
        action="store_true",
        help="do not scale moduli by T/T_ref (seed eq. 7; meant for unfilled elastomers)",
    )
    p.add_argument("--name", default=None, help="material name (default: the output file's stem)")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    # imported here: every CLI start registers all commands, and scipy.optimize is slow to import
    from fmus.support.fit import fit_material
    from fmus.support.isotherms import CELSIUS_TO_KELVIN, load_isotherms
    from fmus.support.material import save_material

    if args.n_terms is not None and not 1 <= args.n_terms <= 60:
        raise DefinitionError(None, "--n-terms", f"expected 1..60 Maxwell terms, got {args.n_terms}")
    data = load_isotherms(args.isotherms)
    out = Path(args.out)
    name = args.name or out.stem
    fit = fit_material(
        data,
        reference_temperature=args.reference_temperature_c + CELSIUS_TO_KELVIN,
        law=args.law,
        glass_transition_temperature=args.glass_transition_c + CELSIUS_TO_KELVIN,
        use_kinetic_factor=not args.no_kinetic_factor,
        n_terms=args.n_terms,
        name=name,
    )
    summary = fit.summary_dict()
    save_material(
        fit.material,
        out,
        extra={"fit": summary},
        header=f"Fitted by rotorcosim fit-material from {data.source}.\nUnits: Pa, s, K.",
    )
    result = {
        "material": str(out),
        "name": name,
        "n_terms": fit.material.prony.n_terms,
        "shift": fit.material.shift.to_dict(),
        "reference_temperature_c": args.reference_temperature_c,
        "equilibrium_modulus_pa": float(fit.material.prony.equilibrium_modulus),
        "moduli_pa": fit.material.prony.moduli,
        "relaxation_times_s": fit.material.prony.relaxation_times,
        **summary,
    }
    if args.plot:
        from fmus.support.plot import plot_master_curve

        result["plot"] = str(plot_master_curve(fit, args.plot))
    shift_txt = ", ".join(f"{k}={v:.4g}" for k, v in fit.material.shift.to_dict().items() if k != "law")
    law_txt = (
        f"free shifts, WLF through them (rms {fit.law_log10_shift_rms:.3g} in log10 a_T)"
        if args.law == "free"
        else args.law.upper()
    )
    result["summary"] = (
        f"{name}: {fit.material.prony.n_terms} Maxwell terms, {law_txt} ({shift_txt}) at "
        f"{args.reference_temperature_c:g} degC; rms error E' {summary['rms_storage_error_pct']:.2f} %, "
        f"loss factor {summary['rms_loss_factor_error_pct']:.2f} % over {summary['points']} points "
        f"-> {out}" + (f", plot {result['plot']}" if args.plot else "")
    )
    return result
