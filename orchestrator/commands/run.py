"""``rotorcosim run SYSTEM`` — co-simulate an SSP system with the fixed-step master."""

from __future__ import annotations

from fmus.errors import DefinitionError, RotorcosimError
from orchestrator.checks import finite_float, output_file, plot_file, positive_float
from orchestrator.master import load_system, n_steps_for, simulate
from orchestrator.ssp import parse_overrides


class EarlyStop(RotorcosimError):
    """The run ended before its stop time (fmi2Discard) and --allow-early-stop was not given."""

    exit_code = 3


def register(sub):
    p = sub.add_parser(
        "run",
        help="co-simulate an SSP system (.ssp, directory or .ssd) with the fixed-step master",
        description="Co-simulate an SSP 1.0 or 2.0 system. Stop time and step size default to the SSD's "
        "DefaultExperiment and its org.rotorcosim.step annotation.",
    )
    p.add_argument("system", help=".ssp archive, directory holding SystemStructure.ssd, or the .ssd file")
    p.add_argument("--stop-time", type=finite_float, help="stop time [s] (default: DefaultExperiment stopTime)")
    p.add_argument(
        "--start-time", type=finite_float, help="start time [s] (default: DefaultExperiment startTime or 0)"
    )
    p.add_argument(
        "--step", type=positive_float, help="macro step [s] (default: the SSD's org.rotorcosim.step annotation)"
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
    p.add_argument(
        "--isolate",
        action="store_true",
        help="host the FMUs in a child process: a crash, exit() or hang of an FMU becomes an error naming "
        "the component and call, with the finished rows kept (without it, an FMU that crashes ends "
        "rotorcosim itself)",
    )
    p.add_argument(
        "--step-timeout",
        type=positive_float,
        default=None,
        metavar="S",
        help="with --isolate: kill the run when one FMI call takes longer than S seconds (default 600)",
    )
    p.add_argument(
        "--allow-early-stop",
        action="store_true",
        help="exit 0 when an FMU ends the run early with fmi2Discard (default: exit 3)",
    )
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    if args.out is not None:
        output_file(args.out, "--out")
    if args.plot is not None:
        plot_file(args.plot, "--plot")
    if args.step_timeout is not None and not args.isolate:
        raise RotorcosimError("--step-timeout needs --isolate (an FMU hung in this process cannot be stopped)")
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
        try:
            n_steps_for(start, stop, step)
        except DefinitionError as exc:
            raise DefinitionError(s.file, "--start-time/--stop-time/--step or DefaultExperiment", exc.message) from None
        args.algorithm = (args.algorithm or s.algorithm or "jacobi").replace("-", "_")
        if not args.isolate:
            result = simulate(
                system,
                stop_time=stop,
                step_size=step,
                algorithm=args.algorithm,
                start_time=start,
                record=args.record,
                result_file=args.out,
                progress=args.progress,
                handle_signals=True,
            )
    finally:
        system.close()
    if args.isolate:
        from orchestrator.isolation import DEFAULT_STEP_TIMEOUT, simulate_isolated

        result = simulate_isolated(
            args.system,
            parameter_set=args.parameter_set,
            overrides=parse_overrides(args.param),
            stop_time=stop,
            step_size=step,
            algorithm=args.algorithm,
            start_time=start,
            record=args.record,
            result_file=args.out,
            step_timeout=args.step_timeout or DEFAULT_STEP_TIMEOUT,
            handle_signals=True,
            progress=args.progress,
        )
    if result.stopped_early and not args.allow_early_stop:
        where = f"; results up to t={result.time[-1]:.9g} s are in {args.out} (marked incomplete)" if args.out else ""
        raise EarlyStop(f"run ended before its stop time: {result.stopped_early}{where} "
                        "(--allow-early-stop accepts this)")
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
