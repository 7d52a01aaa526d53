"""``rotorcosim identify SYSTEM --experiment EXP.toml --out DATASET_DIR`` — system identification in co-simulation."""

from __future__ import annotations

from pathlib import Path

from orchestrator.checks import positive_int
from orchestrator.commands._system_args import add_system_arguments, simulator_from_args


def register(sub):
    p = sub.add_parser(
        "identify",
        help="run a system-identification experiment in co-simulation and write a dataset + Bode plots",
        description="Runs the experiment file's excitation on the system's input connectors through the "
        "co-simulation master (independent runs in parallel through Dask) and writes the measured FRFs "
        "(or unbalance response) as a dataset in the docs/data-formats.md format, plus bode.png.",
    )
    p.add_argument("system", help="SSP system: .ssp archive, directory with SystemStructure.ssd, or .ssd")
    p.add_argument("--experiment", required=True, help="experiment TOML file (docs/experiments.md)")
    p.add_argument("--out", required=True, help="dataset directory to write")
    add_system_arguments(p)
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address (default: a LocalCluster on this machine); 'serial' to run "
                   "in this process")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="LocalCluster worker processes (default: cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--time-series", action="store_true",
                   help="also write the raw records of every run as a time-series dataset in OUT/timeseries/ "
                   "(one CSV per run: time_s, the inputs it drove, the outputs; readable by `calibrate --data "
                   "OUT/timeseries`, see docs/experiments.md); refused above 2 GiB of records")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    from orchestrator.experiments import load_experiment
    from orchestrator.experiments.identify import identify
    from orchestrator.frf import FrfEstimate
    from orchestrator.plot_frf import plot_frf, plot_unbalance_response

    exp = load_experiment(args.experiment)
    sim, algorithm = simulator_from_args(args)
    out = Path(args.out)
    result, dataset = identify(exp, sim, out, scheduler=args.scheduler, n_workers=args.workers,
                               progress=not args.no_progress, time_series=args.time_series,
                               units=_connector_units(args.system) if args.time_series else None)
    plot = out / ("bode.png" if isinstance(result, FrfEstimate) else "unbalance.png")
    if isinstance(result, FrfEstimate):
        plot_frf(result, plot, title=f"{exp.system or Path(args.system).name}: {exp.kind} ({algorithm})")
    else:
        plot_unbalance_response(result, plot, unit=exp.units or "m",
                                title=f"{exp.system or Path(args.system).name}: run-up ({algorithm})")
    n = len(getattr(result, "frequency_hz", getattr(result, "speed_hz", ())))
    payload = {"dataset": str(dataset), "plot": str(plot), "kind": exp.kind, "points": n,
               "inputs": list(getattr(result, "inputs", ())), "outputs": list(result.outputs),
               "algorithm": algorithm, "complete": True,
               "summary": f"{exp.kind}: {n} points -> {dataset} (plot {plot})"}
    if args.time_series:
        from orchestrator.experiments.identify import TIME_SERIES_FOLDER

        payload["time_series"] = str(out / TIME_SERIES_FOLDER / "dataset.toml")
        payload["summary"] += f"; time series -> {payload['time_series']}"
    return payload


def _connector_units(system) -> dict[str, str]:
    """{connector: unit} of the system's connectors (the units its records are in)."""
    from orchestrator.ssp import read_ssp

    structure = read_ssp(system)
    try:
        return {c.name: c.unit for c in structure.connectors if c.unit}
    finally:
        structure.cleanup()
