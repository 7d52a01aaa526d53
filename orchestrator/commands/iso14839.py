"""``rotorcosim iso14839 SYSTEM [--plot FILE.png]`` — peak sensitivity per injection point and its zone.

Computed on the analytic loop of the system (:func:`orchestrator.analysis.system_loop`: the discrete model
of the co-simulation at the declared step and coupling scheme), not by running an experiment: the
sensitivity of each system input ``exc_k`` is the transfer to the command it is added to
(:mod:`orchestrator.analysis.sensitivity` gives the rule), on a fine grid up to the controller's Nyquist
frequency. ISO 14839-3 zones: A < 3, B < 4, C < 5, D otherwise.
"""

from __future__ import annotations

import numpy as np

from orchestrator.checks import int_at_least, plot_file, positive_float
from orchestrator.commands._system_args import add_system_arguments

#: Fewest linear grid points accepted for --points.
MIN_POINTS = 1000


def register(sub):
    p = sub.add_parser("iso14839", help="ISO 14839-3 peak sensitivity of each injection point (analytic loop)")
    p.add_argument("system", help="SSP system (directory, .ssd or .ssp)")
    add_system_arguments(p)
    p.add_argument(
        "--step-size", type=positive_float, default=None,
        help="communication step [s] (default: the system's declared step)",
    )
    p.add_argument(
        "--input",
        action="append",
        default=None,
        metavar="NAME",
        dest="inputs",
        help="system input to grade (repeatable; default: every input driving a '*.exc' input)",
    )
    p.add_argument(
        "--points",
        type=int_at_least(MIN_POINTS),
        default=12000,
        help=f"linear grid points up to Nyquist (default 12000, at least {MIN_POINTS}: a coarser grid can step "
        "over the peak of a lightly damped mode before the refinement around peaks sees it)",
    )
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write |S| per channel with the zone limits")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    from orchestrator.analysis import analytic_sensitivity, command_path, nyquist_hz, system_loop
    from orchestrator.analysis.loop import dominant_pole
    from orchestrator.ssp import parse_overrides

    if args.plot is not None:
        plot_file(args.plot, "--plot")  # before the work, not after it
    loop = system_loop(
        args.system,
        parameter_set=args.parameter_set,
        overrides=parse_overrides(args.param),
        step_size=args.step_size,
        algorithm=args.algorithm,
    )
    report = analytic_sensitivity(loop, inputs=args.inputs, points=args.points)
    rho, _ = dominant_pole(loop)
    channels = []
    for name, peak, f, zone in zip(report.channels, report.peak, report.peak_frequency_hz, report.zones, strict=True):
        path = command_path(loop, name)
        channels.append(
            {
                "input": name,
                "command": ".".join(path.command),
                "peak": float(peak),
                "peak_db": float(20 * np.log10(peak)),
                "peak_frequency_hz": float(f),
                "zone": zone,
            }
        )
    out = {
        "system": str(args.system),
        "algorithm": loop.algorithm,
        "step_size": loop.step_size,
        "nyquist_hz": nyquist_hz(loop),
        "spectral_radius": rho,
        "channels": channels,
        "zone": report.zone,
    }
    if args.plot:
        from orchestrator.plot_frf import plot_sensitivity

        plot_sensitivity(report, args.plot, title=f"{args.system}: input sensitivity (analytic loop)")
        out["plot"] = str(args.plot)
    lines = [
        f"{args.system}: ISO 14839-3 zone {report.zone} ({loop.algorithm}, h = {loop.step_size:g} s, "
        f"{len(report.frequency_hz)} frequencies up to {nyquist_hz(loop):g} Hz)"
    ]
    lines += [
        f"  {c['input']:<12} -> {c['command']:<16} peak {c['peak']:6.3f} ({c['peak_db']:5.2f} dB) at "
        f"{c['peak_frequency_hz']:8.2f} Hz  zone {c['zone']}"
        for c in channels
    ]
    out["summary"] = "\n".join(lines)
    return out
