"""``rotorcosim check-coupling SYSTEM`` — how far the co-simulation's scheme and step are from the physics.

The co-simulation's FRFs and poles (its analytic model at the step and scheme) against the physically timed
sampled-data reference (:mod:`orchestrator.reference`): worst dB / degree error per channel and where it
peaks, pole shifts, pass/fail against the tolerances, and the largest step ``Ts / N`` per scheme that meets
them (:mod:`orchestrator.coupling_check`). Converters are taken as ideal and the force law as linearized: the
check is about timing, not about nonlinearity. Continuous system inputs are held over the macro step in the
reference, as the master applies them; the report says which inputs that concerns.
"""

from __future__ import annotations

from orchestrator.commands._system_args import add_system_arguments


def register(sub):
    p = sub.add_parser("check-coupling",
                       help="co-simulation FRF/pole error vs the exact sampled-data reference, per scheme and step")
    p.add_argument("system", help="SSP system (directory, .ssd or .ssp)")
    add_system_arguments(p)
    p.add_argument("--step", type=float, default=None, metavar="H",
                   help="communication step [s] (default: the system's declared step)")
    p.add_argument("--tolerance-db", type=float, default=0.5, help="magnitude tolerance [dB] (default 0.5)")
    p.add_argument("--tolerance-deg", type=float, default=3.0, help="phase tolerance [deg] (default 3)")
    p.add_argument("--pole-tolerance", type=float, default=0.01,
                   help="relative natural-frequency shift allowed per pole (default 0.01)")
    p.add_argument("--zeta-tolerance", type=float, default=0.002,
                   help="damping-ratio change allowed per pole (default 0.002)")
    p.add_argument("--fmin", type=float, default=5.0, help="lowest frequency checked [Hz] (default 5)")
    p.add_argument("--fmax", type=float, default=1000.0, help="highest frequency checked [Hz] (default 1000)")
    p.add_argument("--no-search", action="store_true", help="skip the search for the largest passing step")
    p.add_argument("--divisors", default="1,2,4,5,8,10,16,20", metavar="N,N,...",
                   help="steps Ts/N tried by the search (default 1,2,4,5,8,10,16,20)")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write the error vs frequency per channel")
    p.set_defaults(func=run)
    return p


def _tolerances(args):
    from orchestrator.coupling_check import CouplingCheckError, Tolerances

    for name in ("tolerance_db", "tolerance_deg", "pole_tolerance", "zeta_tolerance", "fmin", "fmax"):
        v = getattr(args, name)
        if not v > 0 or v == float("inf"):
            raise CouplingCheckError(f"--{name.replace('_', '-')} must be a finite number > 0, got {v!r}")
    if args.fmin >= args.fmax:
        raise CouplingCheckError(f"--fmin {args.fmin:g} Hz must be below --fmax {args.fmax:g} Hz")
    return Tolerances(args.tolerance_db, args.tolerance_deg, args.pole_tolerance, args.zeta_tolerance,
                      args.fmin, args.fmax)


def run(args) -> dict:
    import warnings

    from orchestrator.commands._system_args import system_algorithm
    from orchestrator.coupling_check import SCHEMES, CouplingCheckError, check_coupling, largest_passing_step
    from orchestrator.master import load_system
    from orchestrator.reference import reference_from_system
    from orchestrator.ssp import parse_overrides

    tol = _tolerances(args)
    try:
        divisors = [int(n) for n in args.divisors.split(",")]
    except ValueError:
        msg = f"--divisors must be a comma-separated list of integers, got {args.divisors!r}"
        raise CouplingCheckError(msg) from None
    algorithm = system_algorithm(args.system, args.algorithm)
    overrides = parse_overrides(args.param)
    system = load_system(args.system, parameter_set=args.parameter_set, overrides=overrides)
    try:
        step = args.step if args.step is not None else system.structure.step_size
        if step is None:
            raise CouplingCheckError(f"{args.system}: no step declared; pass --step H")
        ref = reference_from_system(system)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report = check_coupling(system, step_size=step, algorithm=algorithm, tolerances=tol, reference=ref)
        search = {}
        if not args.no_search:
            for scheme in SCHEMES:
                search[scheme] = largest_passing_step(system, scheme, tolerances=tol, reference=ref,
                                                      declared=system.structure.step_size, divisors=divisors)
    finally:
        system.close()
    out = {"system": str(args.system), **report.to_dict(), "largest_passing_step": search}
    if args.plot:
        from orchestrator.plot_coupling import plot_coupling

        plot_coupling(report, args.plot, title=f"{args.system}: {algorithm}, h = {step:g} s")
        out["plot"] = str(args.plot)
    d = out
    lines = [f"{args.system}: {algorithm}, h = {step:g} s"
             + (f" (Ts = {ref.sample_period:g} s, delay {ref.controller.delay:g} s)" if ref.controller else "")
             + f": {'PASS' if report.passed else 'FAIL'} (tolerance {tol.db:g} dB, {tol.deg:g} deg, "
             f"poles {100 * tol.pole_rel:g} % / {tol.pole_zeta:g} in zeta, {tol.fmin:g}-{tol.fmax:g} Hz)"]
    if d["note"]:
        lines.append(f"  WARNING: {d['note']}")
    si = d["system_inputs"]
    if si["held"]:
        lines.append(f"  system inputs held over the macro step in the reference as {algorithm} applies them, "
                     f"{si['value_held']}, h = {step:g} s: {', '.join(si['held'])}")
    lagged = d["system_outputs"]["recorded_one_step_late"]
    if lagged:
        lines.append(f"  pass-through outputs recorded one step late (read after the controller's step), so in "
                     f"the reference too: {', '.join(lagged)}")
    if si["digital"]:
        lines.append(f"  digital system inputs (the controller samples that held value at t_k): "
                     f"{', '.join(si['digital'])}")
    if ref.controller:
        lines.append(f"  spectral radius: reference {d['reference_spectral_radius']:.6f}, "
                     f"co-simulation {d['cosim_spectral_radius']:.6f} (per controller period)")
    for c in report.channels:
        lines.append(f"  {c.input:>12} -> {c.output:<12} {c.worst_db:7.3f} dB at {c.worst_db_hz:8.2f} Hz, "
                     f"{c.worst_deg:7.2f} deg at {c.worst_deg_hz:8.2f} Hz  {'ok' if c.passed else 'FAIL'}")
    for p in report.poles:
        if not p.passed:
            lines.append(f"  pole {p.reference_hz:8.2f} Hz zeta {p.reference_zeta:.4f} -> {p.cosim_hz:8.2f} Hz "
                         f"zeta {p.cosim_zeta:.4f} ({100 * p.rel_frequency_shift:.2f} %, "
                         f"{p.zeta_change:+.4f})  FAIL")
    for scheme, res in search.items():
        best = res["step_size"]
        lines.append(f"  largest passing step, {scheme}: "
                     + (f"{best:g} s" if best else f"none down to {res['tried'][-1]['step_size']:g} s"))
    out["summary"] = "\n".join(lines)
    return out
