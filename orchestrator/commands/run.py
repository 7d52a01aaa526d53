"""``rotorcosim run SYSTEM`` — co-simulate an SSP system with the fixed-step master."""

from __future__ import annotations

from fmus.errors import DefinitionError
from orchestrator.master import load_system, n_steps_for, simulate
from orchestrator.ssp import parse_overrides


def register(sub):
    p = sub.add_parser(
        "run",
        help="co-simulate an SSP system (.ssp, directory or .ssd) with the fixed-step master",
        description="Co-simulate an SSP 1.0 system. Stop time and step size default to the SSD's "
        "DefaultExperiment and its org.rotorcosim.step annotation.",
    )
    p.add_argument("system", help=".ssp archive, directory holding SystemStructure.ssd, or the .ssd file")
    p.add_argument("--stop-time", type=float, help="stop time [s] (default: DefaultExperiment stopTime)")
    p.add_argument(
        "--start-time", type=float, help="start time [s] (default: DefaultExperiment startTime or 0)"
    )
    p.add_argument(
        "--step", type=float, help="macro step [s] (default: the SSD's org.rotorcosim.step annotation)"
    )
    p.add_argument(
        "--algorithm",
        choices=["jacobi", "gauss-seidel", "gauss_seidel"],
        default=None,
        help="coupling scheme (default: the system's declared one, else jacobi: one macro-step delay on "
        "every connection)",
    )
    p.add_argument(
        "--out", metavar="FILE.csv", help="write the recorded time series as CSV (written while running)"
    )
    p.add_argument(
        "--parameter-set", metavar="NAME", help=".ssv file, file stem or ParameterSet name to apply"
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="COMP.VAR=VALUE",
        help="override one parameter (repeatable)",
    )
    p.add_argument(
        "--record",
        action="append",
        metavar="NAME",
        help="record this variable ('component.variable' or system connector; default: system outputs)",
    )
    p.add_argument("--plot", metavar="FILE.png", help="plot the recorded variables")
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    system = load_system(args.system, parameter_set=args.parameter_set, overrides=parse_overrides(args.param))
    try:
        s = system.structure
        start = args.start_time if args.start_time is not None else (s.start_time or 0.0)
        stop = args.stop_time if args.stop_time is not None else s.stop_time
        step = args.step if args.step is not None else s.step_size
        if stop is None:
            raise DefinitionError(s.file, "DefaultExperiment.stopTime", "no stop time: give --stop-time")
        if step is None:
            raise DefinitionError(
                s.file, "DefaultExperiment annotation org.rotorcosim.step", "no step size: give --step"
            )
        n_steps_for(start, stop, step)
        args.algorithm = (args.algorithm or s.algorithm or "jacobi").replace("-", "_")
        result = simulate(
            system,
            stop_time=stop,
            step_size=step,
            algorithm=args.algorithm,
            start_time=start,
            record=args.record,
            result_file=args.out,
            progress=args.progress,
        )
    finally:
        system.close()
    simulated = float(result.time[-1] - result.time[0])
    out = {
        "system": str(s.file),
        "algorithm": args.algorithm.replace("-", "_"),
        "start_time": start,
        "stop_time": float(result.time[-1]),
        "step_size": step,
        "steps": result.n_steps,
        "wall_time_s": result.wall_time,
        "real_time_factor": simulated / result.wall_time if result.wall_time > 0 else None,
        "us_per_step": 1e6 * result.wall_time / max(result.n_steps, 1),
        "step_time_s": dict(result.step_time),
        "result_file": None if args.out is None else str(args.out),
        "final": {name: float(result.values[-1, i]) for i, name in enumerate(result.names)},
        "stopped_early": result.stopped_early,
        "parameter_set": s.parameter_set,
    }
    if args.plot:
        from orchestrator.plot_results import plot_result

        out["plot"] = str(plot_result(result, args.plot))
    lines = [
        f"{s.name}: {out['steps']} steps of {step:g} s to t={out['stop_time']:g} s "
        f"({out['algorithm']}), "
        f"{out['wall_time_s']:.3g} s wall, real-time factor {out['real_time_factor'] or 0:.3g}"
    ]
    if result.stopped_early:
        lines.append(f"stopped early: {result.stopped_early}")
    lines += [f"  {k} = {v:.9g}" for k, v in out["final"].items()]
    if args.out:
        lines.append(f"results: {args.out}")
    out["summary"] = "\n".join(lines)
    return out
