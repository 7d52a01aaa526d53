"""``rotorcosim optimize-dampers SYSTEM.toml`` — the PMB rotor's damper design study (seed 000, Table 2)."""

from __future__ import annotations

import json
from pathlib import Path


def register(sub):
    p = sub.add_parser(
        "optimize-dampers",
        help="Pareto search over ring heights, positions and materials of the PMB rotor (Dask-parallel)",
        description="Samples the Table 2 design box (Sobol) for every material pair, evaluates the maximum "
        "relative rotor-stator deflection for each unbalance case over the speed range, and reports the "
        "Pareto front and the minimax design beside the seed's Table 3 design.",
    )
    p.add_argument("system", help="system definition, e.g. examples/pmb_viscoelastic/system.toml")
    p.add_argument("--samples", type=int, default=64, help="Sobol points per material pair (default 64)")
    p.add_argument("--parameter-set", default="design", help="parameter set of the system file (default design)")
    p.add_argument("--speed-min-rpm", type=float, default=10000.0)
    p.add_argument("--speed-max-rpm", type=float, default=30000.0)
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, or 'serial' (default LocalCluster)")
    p.add_argument("--out", default=None, help="folder for pareto.png and study.json (default: none written)")
    p.add_argument("--seed", type=int, default=0, help="Sobol scrambling seed")
    p.set_defaults(func=run)
    return p


def _design_dict(d) -> dict:
    return {k: (float(v) if not isinstance(v, str) else v) for k, v in d.__dict__.items()}


def run(args) -> dict:
    import numpy as np

    from fmus.support.damper_design import objectives
    from fmus.support.pmb_rotor import load_system, load_unbalances
    from orchestrator.studies.damper_design import run_study

    study = run_study(args.system, samples=args.samples, parameter_set=args.parameter_set,
                      speed_min_rpm=args.speed_min_rpm, speed_max_rpm=args.speed_max_rpm, seed=args.seed,
                      scheduler=args.scheduler, progress=not args.json)
    rpm = np.linspace(args.speed_min_rpm, args.speed_max_rpm, 41)
    reference = objectives(load_system(args.system, parameter_set=args.parameter_set),
                           load_unbalances(args.system, parameter_set=args.parameter_set), rpm)
    best = study.chosen
    front = [{"design": _design_dict(study.designs[i]), "objectives_m": study.objectives[i].tolist()}
             for i in np.flatnonzero(study.pareto)]
    out = {
        "designs_evaluated": len(study.designs),
        "unbalance_cases": list(study.unbalances),
        "speed_range_rpm": list(study.speed_range_rpm),
        "chosen": {"design": _design_dict(study.designs[best]), "objectives_m": study.objectives[best].tolist(),
                   "max_relative_deflection_m": float(study.objectives[best].max())},
        "seed_table_3_design": {"objectives_m": reference.tolist(),
                                "max_relative_deflection_m": float(reference.max())},
        "pareto_front": front,
    }
    if args.out:
        from orchestrator.studies.plot_pareto import plot_pareto

        folder = Path(args.out)
        folder.mkdir(parents=True, exist_ok=True)
        labels = tuple(f"max deflection, unbalance {u}" for u in study.unbalances[:2])
        plot_pareto(study.objectives, study.pareto, best, folder / "pareto.png", labels=labels,
                    reference=reference, title="PMB rotor damper design (Table 2 box, both materials)")
        (folder / "study.json").write_text(json.dumps(out, indent=2))
        out["plot"] = str(folder / "pareto.png")
    d = study.designs[best]
    out["summary"] = (
        f"{len(study.designs)} designs, {int(study.pareto.sum())} on the Pareto front; chosen: upper "
        f"{d.height_upper * 1e3:.1f} mm at {d.z_upper * 1e3:.0f} mm ({d.material_upper}), lower "
        f"{d.height_lower * 1e3:.1f} mm at {d.z_lower * 1e3:.0f} mm ({d.material_lower}): max "
        f"{study.objectives[best].max() * 1e6:.0f} um; seed Table 3 design: {reference.max() * 1e6:.0f} um")
    return out
