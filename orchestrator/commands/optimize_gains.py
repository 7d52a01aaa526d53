"""``rotorcosim optimize-gains EXAMPLE`` — control-gain Pareto study of the ship-mounted rotor (seed 001)."""

from __future__ import annotations

import json
from pathlib import Path


def register(sub):
    p = sub.add_parser(
        "optimize-gains",
        help="Pareto search over the control gains of each law of the ship-mounted rotor (Dask-parallel)",
        description="Samples each law's gains (Sobol, log-uniform around Table VII), evaluates the normalized "
        "response J1 = (max + RMS disk response)/gap and current J2 = (max + RMS current)/bias in the example's "
        "sea state (linear closed loop, orchestrator/studies/gain_design.py), and reports the Pareto front and "
        "the point minimizing J1 J2 beside the Table VII gains.",
    )
    p.add_argument("example", help="example folder, e.g. examples/ship_rotor")
    p.add_argument("--law", action="append", choices=["pd", "pid", "te", "fe"], default=None,
                   help="law to study (repeatable; default all four)")
    p.add_argument("--samples", type=int, default=256, help="Sobol points per law (rounded up to a power of 2)")
    p.add_argument("--span", type=float, default=4.0, help="gains sampled within [g/span, g*span] of Table VII")
    p.add_argument("--duration", type=float, default=25.0, help="sea-state record [s] (default 25)")
    p.add_argument("--settle", type=float, default=5.0, help="start of the record left out of the statistics [s]")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, or 'serial' (default LocalCluster)")
    p.add_argument("--out", default=None, help="folder for pareto_<law>.png and gains.json (default: none written)")
    p.add_argument("--seed", type=int, default=0, help="Sobol scrambling seed")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    from orchestrator.studies.gain_design import LAW_LABELS, build_loop, run_study

    loop = build_loop(args.example, duration_s=args.duration, settle_s=args.settle)
    out, lines = {"laws": {}}, []
    folder = Path(args.out) if args.out else None
    if folder:
        folder.mkdir(parents=True, exist_ok=True)
    for law in args.law or ["pd", "pid", "te", "fe"]:
        st = run_study(loop, law, samples=args.samples, span=args.span, seed=args.seed, scheduler=args.scheduler,
                       progress=not args.json)
        best = st.chosen
        res = {"samples": len(st.gains), "stable": int((st.objectives[:, 0] < float("inf")).sum()),
               "pareto_size": int(st.pareto.sum()),
               "chosen": {"gains": dict(zip(st.names, st.gains[best].tolist(), strict=True)),
                          "J1": float(st.objectives[best, 0]), "J2": float(st.objectives[best, 1])},
               "table_vii": {"J1": float(st.reference[0]), "J2": float(st.reference[1])},
               "pareto_front": [{"gains": dict(zip(st.names, st.gains[i].tolist(), strict=True)),
                                 "J1": float(st.objectives[i, 0]), "J2": float(st.objectives[i, 1])}
                                for i in st.pareto.nonzero()[0]]}
        if folder:
            from orchestrator.studies.plot_pareto import plot_pareto

            ok = st.objectives[:, 0] < float("inf")
            plot_pareto(st.objectives[ok], st.pareto[ok], int(ok[:best].sum()), folder / f"pareto_{law}.png",
                        labels=("J1 = (max + RMS response)/gap", "J2 = (max + RMS current)/bias"), scale=1.0,
                        unit="-", reference=st.reference, title=f"{LAW_LABELS[law]} gains, ship in its sea state",
                        reference_label="Table VII gains", chosen_label="chosen (min J1 J2)")
            res["plot"] = str(folder / f"pareto_{law}.png")
        out["laws"][law] = res
        g = ", ".join(f"{k} {v:.4g}" for k, v in res["chosen"]["gains"].items())
        lines.append(f"{LAW_LABELS[law]}: {res['stable']}/{res['samples']} stable, {res['pareto_size']} on the front; "
                     f"chosen {g}: J1 {res['chosen']['J1']:.4g}, J2 {res['chosen']['J2']:.4g} "
                     f"(Table VII: {res['table_vii']['J1']:.4g}, {res['table_vii']['J2']:.4g})")
    if folder:
        (folder / "gains.json").write_text(json.dumps(out, indent=2))
    out["summary"] = "\n".join(lines)
    return out
