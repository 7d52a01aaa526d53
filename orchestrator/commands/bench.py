"""``rotorcosim bench [SYSTEM]`` -- throughput of the co-simulation against the monolithic loop and libcosim."""

from __future__ import annotations

import math
from pathlib import Path

from fmus.errors import DefinitionError

DEFAULT_SYSTEM = Path(__file__).resolve().parents[2] / "examples" / "hmbtr"
#: Applied when the system defines it: a levitation transient makes the controller and actuators work.
DEFAULT_PARAMETER_SET = "levitation"
#: Communication steps of the loop table [s]: the HMBTR controller period Ts = 200 us, Ts/4 and Ts/10.
DEFAULT_STEPS = (2e-4, 5e-5, 2e-5)


def _has_parameter_set(path, name: str) -> bool:
    """Whether the system resolves parameter set ``name`` (errors of the system itself surface later)."""
    from orchestrator.errors import SspError
    from orchestrator.ssp import read_ssp

    try:
        read_ssp(path, parameter_set=name).cleanup()
    except SspError:
        return False
    return True


def register(sub):
    p = sub.add_parser(
        "bench",
        help="throughput of the co-simulation (real-time factor, vs monolithic state space and libcosim)",
        description="Run a closed loop (default: examples/hmbtr with the levitation parameter set, the rotor "
        "0.1 mm off centre) and report the real-time factor and us per step of the master loop (FMU loading "
        "not timed), the doStep time per component, a set/doStep/get profile, the ratio to the same loop as "
        "one discrete state space stepped in numpy, and the ratio of libcosim's time to ours on the same "
        "FMUs. Then, at each --step, a loop table: the Python master and the compiled stepping kernel on the "
        "pythonfmu FMUs and on their native (C) variant (built into a temporary copy), libcosim and our "
        "kernel on the native FMUs (both Jacobi), and the monolithic loop in numpy and in C, with the ratios "
        "and the native goals. Needs the FMUs installed (rotorcosim build-fmus).",
    )
    p.add_argument(
        "system", nargs="?", default=str(DEFAULT_SYSTEM), help=".ssp, directory or .ssd (default: examples/hmbtr)"
    )
    p.add_argument("--stop-time", type=float, default=2.0, help="simulated time [s] (default 2)")
    p.add_argument(
        "--step",
        type=float,
        nargs="+",
        default=list(DEFAULT_STEPS),
        help="communication step(s) [s] of the loop table (default 2e-4 5e-5 2e-5: the HMBTR controller period "
        "Ts, Ts/4 and Ts/10); the first is also the step of the single-loop figures and of the native goals",
    )
    p.add_argument("--repeat", type=int, default=3, help="runs per timing, best reported (default 3)")
    p.add_argument(
        "--parameter-set",
        default=None,
        help="parameter set to apply (default: 'levitation' if the system has one, as examples/hmbtr does: "
        "the rotor starts 0.1 mm off centre; else none; 'none' for the SSD's own values)",
    )
    p.add_argument(
        "--algorithm",
        choices=["jacobi", "gauss-seidel"],
        default=None,
        help="our coupling scheme (default: the system's declared one)",
    )
    p.add_argument("--no-libcosim", action="store_true", help="skip the libcosim comparison")
    p.add_argument("--no-profile", action="store_true", help="skip the per-component set/doStep/get profile")
    p.add_argument(
        "--no-native",
        action="store_true",
        help="skip the native (C) variant of the FMUs (by default built into a temporary copy of the example)",
    )
    p.add_argument("--native-system", default=None, help="a native variant of SYSTEM built elsewhere (not rebuilt)")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    from orchestrator.bench import bench_system

    if args.repeat < 1:
        raise DefinitionError(None, "--repeat", f"must be at least 1, not {args.repeat}")
    steps = args.step if isinstance(args.step, list) else [args.step]
    for h in steps:
        if not (math.isfinite(h) and h > 0):
            raise DefinitionError(None, "--step", f"must be positive and finite, not {h!r}")
    if args.parameter_set is None:
        parameter_set = DEFAULT_PARAMETER_SET if _has_parameter_set(args.system, DEFAULT_PARAMETER_SET) else None
    else:
        parameter_set = None if args.parameter_set.lower() == "none" else args.parameter_set
    return bench_system(
        args.system,
        stop_time=args.stop_time,
        step_size=steps[0],
        step_sizes=steps,
        repeat=args.repeat,
        parameter_set=parameter_set,
        algorithm=args.algorithm,
        libcosim=not args.no_libcosim,
        profile=not args.no_profile,
        native=not args.no_native,
        native_system=args.native_system,
    )
