"""``rotorcosim campbell ROTOR --speeds-rpm A:B:N [--plot FILE.png]`` — Campbell diagram, critical speeds."""

from __future__ import annotations

import numpy as np

from fmus.errors import DefinitionError
from fmus.rotor import campbell, load_rotor


def _speeds(text: str) -> np.ndarray:
    try:
        a, b, n = text.split(":")
        a, b, n = float(a), float(b), int(n)
    except ValueError:
        raise DefinitionError(
            None, "--speeds-rpm", f"expected A:B:N (rpm, rpm, count), got {text!r}"
        ) from None
    if not (np.isfinite(a) and np.isfinite(b)) or n > 100_000:
        raise DefinitionError(None, "--speeds-rpm", f"need finite speeds and N <= 100000, got {text!r}")
    if n < 2 or not b > a >= 0:
        raise DefinitionError(None, "--speeds-rpm", f"need 0 <= A < B and N >= 2, got {text!r}")
    return np.linspace(a, b, n)


def register(sub):
    p = sub.add_parser("campbell", help="Campbell diagram and critical speeds of a rotor file")
    p.add_argument("rotor", help="rotor definition TOML")
    p.add_argument("--speeds-rpm", required=True, help="speed grid A:B:N [rpm]")
    p.add_argument("--n-modes", type=int, default=12, help="modes tracked per speed (default 12)")
    p.add_argument("--plot", metavar="FILE.png", help="write the Campbell plot here")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    rpm = _speeds(args.speeds_rpm)
    if args.n_modes <= 0:
        raise DefinitionError(None, "--n-modes", f"must be >= 1, got {args.n_modes}")
    from fmus.rotor.analysis_notes import OVERDAMPED_RULE, analysis_notes

    definition = load_rotor(args.rotor)
    res = campbell(definition, rpm * 2 * np.pi / 60, n_modes=args.n_modes)
    out = res.to_dict()
    out["rotor"] = args.rotor
    notes, note_lines = analysis_notes(definition)
    out.update(notes)
    out["overdamped_rule"] = f"{OVERDAMPED_RULE}: never tracked"
    if args.plot:
        from fmus.rotor.plot import plot_campbell

        plot_campbell(res, args.plot, title=args.rotor)
        out["plot"] = args.plot
    crit = ", ".join(f"{c:.0f}" for c in res.critical_speeds_rpm) or "none in range"
    out["summary"] = "\n".join([f"{args.rotor}: forward critical speeds [rpm]: {crit}", *note_lines,
                                f"  ({OVERDAMPED_RULE}: never tracked)"])
    return out
