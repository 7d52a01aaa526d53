"""``rotorcosim calibrate SYSTEM --data DATASET_DIR --out DIR`` — find what the model lacks, add it, report.

Writes ``DIR/report.md`` (+ ``overlay.png``, ``residual.png``), ``DIR/calibration.json`` and the augmented
system ``DIR/augmented/`` (the original system with ``calibrated.ssv`` bound), and prints the JSON of
docs/data-formats.md with ``--json``.
"""

from __future__ import annotations

import json
from pathlib import Path

from orchestrator.checks import nonnegative_float, nonnegative_int, positive_float
from orchestrator.commands._system_args import add_system_arguments, system_algorithm

TIMESERIES_SEGMENTS = 8  # Welch segments of the H1 estimate of a time-series dataset


def register(sub):
    p = sub.add_parser(
        "calibrate",
        help="fit the model to measured FRFs: trace the residual to missing effects, add them, report",
        description="Computes the dataset's channels on the system's analytic loop model (the co-simulated "
        "loop with the master's coupling delays), ranks every candidate effect of the library by a "
        "bounded regularized fit and the BIC, adds the best while the BIC improves, and writes the "
        "augmented system, a report and plots.",
    )
    p.add_argument("system", help="SSP system (directory with SystemStructure.ssd, or the .ssd), a PMB "
                   "system.toml (examples/pmb_viscoelastic: unbalance-response datasets), or an FE rotor "
                   "file (kind = 'fe') with a modal dataset (FE model updating)")
    p.add_argument("--data", required=True, help="measured dataset directory (docs/data-formats.md: kind frf or "
                   "timeseries)")
    p.add_argument("--out", required=True, help="output directory for the report and the augmented system")
    add_system_arguments(p)
    p.add_argument("--step", type=positive_float, default=None, help="communication step [s] (default: the system's)")
    p.add_argument("--max-effects", type=nonnegative_int, default=4, help="most effects to add (default 4)")
    p.add_argument("--min-delta-bic", type=nonnegative_float, default=10.0,
                   help="BIC improvement an effect must bring to be added (default 10)")
    p.add_argument("--verify-experiment", metavar="EXP.toml", default=None,
                   help="also co-simulate this experiment on the augmented system and report its error "
                   "against the data (the re-run with the real FMUs)")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address for the candidate fits; 'serial' to fit in this process "
                   "(default: a LocalCluster)")
    p.set_defaults(func=run)
    return p


def _units(system) -> dict[str, str]:
    units = {c.name: c.unit for c in system.structure.connectors}
    return {f"{o}/{i}": f"{units[o]}/{units[i]}" for o in system.outputs for i in system.inputs
            if units.get(o) and units.get(i)}


def run(args) -> dict:
    from orchestrator.calibration.modal.cli import is_rotor_file, run_modal

    if is_rotor_file(args.system):  # an FE rotor file: modal updating (docs/data-formats.md, "Modal datasets")
        return run_modal(args)
    if str(args.system).endswith(".toml"):
        return _run_pmb(args)
    from orchestrator.calibration.calibrate import calibrate
    from orchestrator.calibration.report import write_report
    from orchestrator.calibration.system_io import (
        frf_data_from_dataset,
        frf_data_from_timeseries,
        write_augmented_system,
    )
    from orchestrator.dataset import read_dataset
    from orchestrator.errors import DefinitionError
    from orchestrator.linear_providers import loop_from_system
    from orchestrator.master import load_system
    from orchestrator.ssp import parse_overrides

    algorithm = system_algorithm(args.system, args.algorithm)
    system = load_system(args.system, parameter_set=args.parameter_set, overrides=parse_overrides(args.param))
    try:
        step = args.step or system.structure.step_size
        if not step:
            raise DefinitionError(args.system, "--step", "the system declares no step size; give --step")
        dataset = read_dataset(args.data, known_inputs=system.inputs, known_outputs=system.outputs,
                               expected_units=_units(system), min_points=8)
        spec = loop_from_system(system, step_size=step, algorithm=algorithm)
        if dataset.kind == "timeseries":
            # The loop's period at the record rate (h = Ts / N with a sampled controller): the estimate
            # takes the input at the N - 1 folded frequencies of each line as regressors (harmonic_h1).
            period = spec.periodic_system().period
            data, n_eff = frf_data_from_timeseries(dataset, step_size=step, inputs=system.inputs,
                                                   outputs=system.outputs, segments=TIMESERIES_SEGMENTS,
                                                   period=period)
        else:
            data = frf_data_from_dataset(dataset, step_size=step)
        from orchestrator.calibration.noise import from_dataset

        if dataset.kind == "timeseries":
            # The (equivalent) coherence and the number of averages (Welch segments' effective number, or
            # the periods of a periodic excitation) give each line's variance.
            noise = from_dataset(data, averages=n_eff, noise_relative=dataset.noise_relative,
                                 file=str(Path(dataset.path) / "dataset.toml"))
            # Above the loop's bandwidth the response drowns in the output noise: ln H of such lines is far
            # from Gaussian and, hundreds of them, they would outweigh the informative ones in the fits. The
            # band ends at the last line that some channel resolves.
            data = _resolved_band(data, noise)
            noise = from_dataset(data, averages=n_eff, noise_relative=dataset.noise_relative,
                                 file=str(Path(dataset.path) / "dataset.toml"))
        else:
            noise = from_dataset(data, averages=dataset.averages, noise_relative=dataset.noise_relative,
                                 file=str(Path(dataset.path) / "dataset.toml"))
        ssd = Path(system.structure.file)
        system_io_inputs, system_io_outputs = system.inputs, system.outputs
    finally:
        system.close()
    accept = None
    if dataset.kind == "timeseries":
        accept = _TimeDomainCheck(dataset, step, system_io_inputs, system_io_outputs)
    result = calibrate(spec, data, max_effects=args.max_effects, min_delta_bic=args.min_delta_bic,
                       parallel=args.scheduler != "serial", scheduler=args.scheduler, progress=not args.json,
                       noise=noise, accept=accept)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    augmented = None
    if result.effects:
        augmented = write_augmented_system(ssd, out / "augmented", result.spec, note=_note(result, args.data))
    # Error after, from the written system itself: what a user reloads is what was fitted.
    after_spec = result.spec
    if augmented:
        reloaded = load_system(augmented, parameter_set=args.parameter_set,
                               overrides=parse_overrides(args.param))
        try:
            after_spec = loop_from_system(reloaded, step_size=step, algorithm=algorithm)
        finally:
            reloaded.close()
    channels = list(data.channels)
    before_H = spec.frf(data.frequency_hz, channels)
    after_H = after_spec.frf(data.frequency_hz, channels)
    from orchestrator.calibration.residual import residual

    error_reloaded = residual(data, after_H).error
    verified = None
    if args.verify_experiment:
        verified = _verify(args, augmented or Path(args.system), data, out, algorithm)
    write_report(result, data, out, model_before=before_H, model_after=after_H, system=str(args.system),
                 dataset=str(args.data), augmented_system=None if augmented is None else str(augmented))
    if verified is not None:
        with open(out / "report.md", "a") as fh:
            fh.write(f"## Re-run in co-simulation\n\n`{args.verify_experiment}` co-simulated on the augmented "
                     f"system with the real FMUs: error against the data {verified:.4g} (analytic model: "
                     f"{error_reloaded:.4g}). Its dataset: `{out / 'verification_dataset'}`.\n")
    extra = {"algorithm": algorithm}
    if dataset.kind == "timeseries":
        extra["time_domain_residual"] = _timeseries_section(out, spec, after_spec, dataset, step,
                                                            system_io_inputs, system_io_outputs)
    from orchestrator.calibration.report import verdict_section

    with open(out / "report.md", "a") as fh:
        fh.write(verdict_section(result))
    if verified is not None:
        extra["error_after_cosimulated"] = verified
    return _payload(result, out, augmented, error_reloaded, extra)


def _resolved_band(data, noise):
    """``data`` up to its last line that some channel resolves (:attr:`NoiseFloor.resolved`), at least 8
    lines; unchanged without a floor."""
    import numpy as np

    from orchestrator.calibration.residual import FrfData

    if noise is None:
        return data
    rows = np.flatnonzero(noise.resolved.any(axis=1))
    last = max(int(rows[-1]) + 1 if rows.size else 0, 8)
    if last >= len(data.frequency_hz):
        return data
    return FrfData(data.frequency_hz[:last], data.H[:last], data.coherence[:last], data.channels)


def _note(result, data_path) -> str:
    names = ", ".join(f"{e.fit.candidate} at {e.fit.target}" for e in result.effects)
    return f"rotorcosim calibrate against {data_path}: {names}"


def _payload(result, out: Path, augmented, error_reloaded: float, extra: dict) -> dict:
    """The JSON of docs/data-formats.md (+ extras), written to ``out/calibration.json``, with a human summary."""
    from orchestrator.calibration.report import result_json

    payload = result_json(result, augmented_system=None if augmented is None else str(augmented))
    payload.update(error_after_reloaded=error_reloaded, report=str(out / "report.md"), **extra)
    payload["verdict"] = payload.pop("verdict")  # the conclusion stays the last entry
    (out / "calibration.json").write_text(json.dumps(payload, indent=2, default=float))
    found = ", ".join(f"{e['type']} ({e['target']})" for e in payload["effects"]) or "no effect found"
    payload["summary"] = (f"error {result.error_before:.4g} -> {result.error_after:.4g}: {found}\n"
                          f"verdict: {payload['verdict']}\n"
                          f"report: {out / 'report.md'}" + (f"\naugmented system: {augmented}" if augmented else ""))
    return payload


def _verify(args, system_dir, data, out: Path, algorithm: str) -> float:
    """Co-simulate the experiment on ``system_dir`` and return its error against ``data``."""
    import numpy as np

    from orchestrator.calibration.residual import residual
    from orchestrator.errors import DatasetError
    from orchestrator.experiments import load_experiment
    from orchestrator.experiments.identify import identify
    from orchestrator.master import SystemSimulator
    from orchestrator.ssp import parse_overrides

    exp = load_experiment(args.verify_experiment)
    sim = SystemSimulator(str(system_dir), parameter_set=args.parameter_set,
                          overrides=tuple(sorted(parse_overrides(args.param).items())), algorithm=algorithm)
    est, _ = identify(exp, sim, out / "verification_dataset", scheduler=args.scheduler, progress=not args.json)
    if est.frequency_hz.shape != data.frequency_hz.shape or not np.allclose(est.frequency_hz, data.frequency_hz):
        raise DatasetError(f"{args.verify_experiment}: its frequencies differ from the data's; verification "
                           "needs the experiment that produced the data")
    H = np.stack([est.H[:, est.outputs.index(o), est.inputs.index(i)] for i, o in data.channels], axis=1)
    return residual(data, H).error


class _TimeDomainCheck:
    """The time-series path's extra test: an effect is accepted only if the time-domain residual falls.

    The residual is the relative RMS over every file and output of the measured outputs minus the loop's
    exact time response to the measured inputs (:func:`orchestrator.calibration.system_io.timeseries_residual`).
    """

    def __init__(self, dataset, step, inputs, outputs):
        self.args = (dataset, step, inputs, outputs)
        self._cache: dict[int, float] = {}

    def total(self, spec) -> float:
        import numpy as np

        from orchestrator.calibration.system_io import timeseries_residual

        key = id(spec)
        if key not in self._cache:
            dataset, step, inputs, outputs = self.args
            res = timeseries_residual(spec, dataset, step_size=step, inputs=inputs, outputs=outputs)
            self._cache[key] = float(np.sqrt(np.mean([r["relative_rms"] ** 2 for per in res.values()
                                                      for r in per.values()])))
        return self._cache[key]

    def __call__(self, candidate, current) -> tuple[bool, str]:
        before, after = self.total(current), self.total(candidate)
        ok = after < before
        return ok, (f"time-domain residual (relative RMS) {before:.4g} -> {after:.4g}"
                    + ("" if ok else ": it does not fall"))


def _timeseries_section(out: Path, before, after, dataset, step, inputs, outputs) -> dict:
    """Append the time-domain residual (RMS and spectrum, before and after) to the report, with a plot;
    return the totals ``{"relative_rms_before", "relative_rms_after"}``."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from orchestrator.calibration.system_io import timeseries_residual

    res_b = timeseries_residual(before, dataset, step_size=step, inputs=inputs, outputs=outputs)
    res_a = timeseries_residual(after, dataset, step_size=step, inputs=inputs, outputs=outputs)
    fig, ax = plt.subplots(figsize=(7, 4))
    lines = ["## Time-domain residual", "", "| file | output | RMS before | RMS after | relative before | after |",
             "|---|---|---|---|---|---|"]
    for file, per in res_b.items():
        for o, rb in per.items():
            ra = res_a[file][o]
            lines.append(f"| {file} | {o} | {rb['rms']:.3g} | {ra['rms']:.3g} | {rb['relative_rms']:.3g} | "
                         f"{ra['relative_rms']:.3g} |")
            ax.semilogy(rb["frequency_hz"], rb["psd"], "C1", lw=0.8)
            ax.semilogy(ra["frequency_hz"], ra["psd"], "C0", lw=0.8)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("residual PSD [unit^2/Hz]")
    ax.set_title("residual spectrum: before (orange), after (blue)")
    fig.tight_layout()
    fig.savefig(out / "residual_spectrum.png", dpi=110)
    plt.close(fig)
    tot = {k: float(np.sqrt(np.mean([r["relative_rms"] ** 2 for per in res.values() for r in per.values()])))
           for k, res in (("relative_rms_before", res_b), ("relative_rms_after", res_a))}
    lines += ["", f"Total relative RMS: {tot['relative_rms_before']:.4g} before, "
              f"{tot['relative_rms_after']:.4g} after.", "", "![residual spectrum](residual_spectrum.png)", ""]
    with open(out / "report.md", "a") as fh:
        fh.write("\n".join(lines))
    return tot


def _run_pmb(args) -> dict:
    """Calibration of a PMB ``system.toml`` against an unbalance-response dataset."""
    from orchestrator.calibration.calibrate import calibrate
    from orchestrator.calibration.pmb_model import (
        PmbCalibrationModel,
        frf_data_from_unbalance,
        write_calibrated_parameter_set,
    )
    from orchestrator.calibration.report import write_report
    from orchestrator.calibration.residual import residual
    from orchestrator.dataset import read_dataset

    pset = args.parameter_set or "design"
    model = PmbCalibrationModel.load(args.system, parameter_set=pset)
    dataset = read_dataset(args.data, min_points=8)
    data = frf_data_from_unbalance(dataset, model)
    result = calibrate(model, data, max_effects=args.max_effects, min_delta_bic=args.min_delta_bic,
                       parallel=args.scheduler != "serial", scheduler=args.scheduler, progress=not args.json)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    augmented, after = None, result.spec
    if result.effects:
        augmented = write_calibrated_parameter_set(result.spec, out / "augmented", note=_note(result, args.data))
        after = PmbCalibrationModel.load(augmented, parameter_set="calibrated")
    channels = list(data.channels)
    after_H = after.frf(data.frequency_hz, channels)
    write_report(result, data, out, model_before=model.frf(data.frequency_hz, channels), model_after=after_H,
                 system=str(args.system), dataset=str(args.data),
                 augmented_system=None if augmented is None else f"{augmented} (parameter set 'calibrated')")
    from orchestrator.calibration.report import verdict_section

    with open(out / "report.md", "a") as fh:
        fh.write(verdict_section(result))
    return _payload(result, out, augmented, residual(data, after_H).error, {"parameter_set": pset})
