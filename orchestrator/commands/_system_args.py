"""Arguments shared by the commands that run an SSP system (not a command itself: no ``register``)."""

from __future__ import annotations


def add_system_arguments(p) -> None:
    """``--parameter-set``, ``--param``, ``--algorithm`` as ``rotorcosim run`` has them."""
    p.add_argument("--parameter-set", default=None, help=".ssv file, stem or ParameterSet name to apply")
    p.add_argument("--param", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override one parameter (repeatable)")
    p.add_argument("--algorithm", choices=["jacobi", "gauss-seidel"], default=None,
                   help="coupling scheme (default: the system's declared one, else jacobi)")


def system_algorithm(path, requested: str | None) -> str:
    """The coupling scheme: the one asked for, else the system's declared default, else Jacobi."""
    if requested:
        return requested.replace("-", "_")
    from orchestrator.ssp import read_ssp

    structure = read_ssp(path)
    try:
        return (structure.algorithm or "jacobi").replace("-", "_")
    finally:
        structure.cleanup()


def simulator_from_args(args):
    """A picklable :class:`orchestrator.master.SystemSimulator` for ``args`` and the scheme it uses."""
    from orchestrator.master import SystemSimulator
    from orchestrator.ssp import parse_overrides

    algorithm = system_algorithm(args.system, args.algorithm)
    overrides = tuple(sorted(parse_overrides(args.param).items()))
    return SystemSimulator(str(args.system), parameter_set=args.parameter_set, overrides=overrides,
                           algorithm=algorithm), algorithm
