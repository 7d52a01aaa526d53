"""``rotorcosim modes ROTOR [--speed-rpm N]`` — natural frequencies, damping ratios and whirl at one speed."""

from __future__ import annotations

import math

from fmus.rotor import load_rotor, modes


def register(sub):
    p = sub.add_parser("modes", help="modes of a rotor file (FE or modal) at one spin speed")
    p.add_argument("rotor", help="rotor definition TOML (kind = 'fe' or 'modal')")
    p.add_argument("--speed-rpm", type=float, default=0.0, help="spin speed [rpm] (default 0)")
    p.add_argument(
        "--n-modes",
        type=int,
        default=None,
        help="report only the lowest N modes (large FE models: fast Ritz-basis solution)",
    )
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    from fmus.errors import DefinitionError

    if not math.isfinite(args.speed_rpm):
        raise DefinitionError(None, "--speed-rpm", f"must be a finite speed, got {args.speed_rpm}")
    if args.n_modes is not None and args.n_modes <= 0:
        raise DefinitionError(None, "--n-modes", f"must be >= 1, got {args.n_modes}")
    from fmus.rotor.analysis_notes import OVERDAMPED_RULE, analysis_notes

    definition = load_rotor(args.rotor)
    res = modes(definition, args.speed_rpm * 2 * math.pi / 60, n_modes=args.n_modes)
    out = res.to_dict()
    out["rotor"] = args.rotor
    notes, note_lines = analysis_notes(definition)
    out.update(notes)
    lines = [f"{args.rotor} at {args.speed_rpm:g} rpm: {res.n_rigid} rigid-body mode(s)", *note_lines]
    lines += [
        f"  {m['frequency_hz']:10.3f} Hz  zeta {m['damping_ratio']:8.4f}  {m['whirl']}" for m in out["modes"]
    ]
    over = out["overdamped_pairs"]
    lines.append(f"  {len(over)} overdamped pair(s) not listed ({OVERDAMPED_RULE})"
                 + "".join(f"\n    {o['eigenvalue_real']:.6g} +/- {o['eigenvalue_imag']:.6g}i rad/s, zeta "
                           f"{o['damping_ratio']:.5f}" for o in over))
    out["summary"] = "\n".join(lines)
    return out
