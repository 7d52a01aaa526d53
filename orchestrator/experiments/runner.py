"""Running an experiment against a simulator: validation, fan-out of the runs, analysis.

Each kind module (``stepped_sine``, ``multisine``, ``chirp``, ``impact``, ``runup``) provides
``max_frequency_hz(exp)``, ``plan(exp, h) -> runs``, ``excite(exp, run, h) -> inputs``,
``reduce(exp, run, series, h)`` (per run, on a worker) and ``combine(exp, runs, parts, h)``.
"""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from functools import partial

import numpy as np

from fmus.errors import RotorcosimError
from orchestrator.errors import ExperimentError
from orchestrator.experiments import chirp, impact, multisine, runup, stepped_sine
from orchestrator.experiments.runs import NotSettled, Run, RunFailure
from orchestrator.sweep import map_points, open_scheduler

__all__ = [
    "ExperimentIncomplete",
    "run_experiment",
    "run_experiment_with_records",
    "record_bytes",
    "MAX_RECORD_BYTES",
    "signals",
    "analyse",
    "plan",
    "check_experiment",
    "frequencies_hz",
]

_KIND_MODULES = {
    "stepped_sine": stepped_sine,
    "multisine": multisine,
    "chirp": chirp,
    "impact": impact,
    "runup": runup,
}


class ExperimentIncomplete(ExperimentError):
    """Some runs failed (unstable loop, not settled, non-finite output).

    ``partial`` holds the result of the runs that succeeded, with ``complete = False`` and the reason; write
    it with :func:`orchestrator.dataset.write_dataset` to keep it (the dataset is then marked incomplete).
    :func:`orchestrator.experiments.identify.identify` does that and sets ``dataset`` to the path written.
    """

    dataset = None
    records = ()  # run_experiment_with_records: the records of the runs that succeeded
    time_series = None  # identify(time_series=True): the time-series dataset.toml written

    def __init__(self, message: str, partial):
        super().__init__(message)
        self.partial = partial


def _step_size(exp, step_size, sim=None):
    h = step_size if step_size is not None else exp.step_size
    if h is None:
        # The system's own declared step (its faithful coupling), when the experiment names none.
        h = getattr(sim, "step_size", None)
    if h is None:
        raise ExperimentError(
            f"{exp.source or 'experiment'}: no step_size given (experiment.step_size, the step_size "
            "argument, or a step declared by the system)"
        )
    if not (np.isfinite(h) and h > 0):
        raise ExperimentError(f"step_size must be a positive number of seconds, got {h!r}")
    return float(h)


def check_experiment(exp, *, step_size: float, nyquist_hz: float | None = None, simulator=None) -> None:
    """Refuse an experiment that cannot run: excitation at/above a Nyquist frequency, unknown connectors.

    Raises
    ------
    ExperimentError
        Naming the file, the connector or the frequency at fault.
    """
    src = exp.source or "experiment"
    f_max = _KIND_MODULES[exp.kind].max_frequency_hz(exp)
    limits = [("the communication step", 0.5 / step_size)]
    if exp.nyquist_hz is not None:
        limits.append(("experiment.nyquist_hz (a sampled component)", exp.nyquist_hz))
    if nyquist_hz is not None:
        limits.append(("the sampled component's Nyquist frequency", nyquist_hz))
    for what, limit in limits:
        if f_max >= limit:
            raise ExperimentError(
                f"{src}: excitation up to {f_max:g} Hz reaches the Nyquist frequency "
                f"{limit:g} Hz of {what}; lower the highest frequency below {limit:g} Hz"
            )
    names = {"input": list(exp.inputs), "output": list(exp.outputs)}
    if exp.kind == "runup":
        names["input"].append(exp.settings.speed_input)
    for side, listed in names.items():
        known = getattr(simulator, side + "s", None)
        if known is None:
            continue
        for name in listed:
            if name not in known:
                raise ExperimentError(
                    f"{src}: {side} connector {name!r} is not a system {side} (known: {', '.join(known)})"
                )


def plan(exp, *, step_size: float | None = None) -> tuple[Run, ...]:
    """The independent runs of the experiment."""
    return _KIND_MODULES[exp.kind].plan(exp, _step_size(exp, step_size))


def frequencies_hz(exp, *, step_size: float | None = None) -> np.ndarray:
    """Frequencies [Hz] (for ``runup``: speeds [Hz]) at which the experiment reports its result.

    Evaluate a model at these to compare it with the experiment point by point.
    """
    h = _step_size(exp, step_size)
    mod = _KIND_MODULES[exp.kind]
    return np.asarray(mod.result_frequencies_hz(exp, h), float)


def signals(exp, step_size: float | None = None) -> list[dict[str, np.ndarray]]:
    """Input arrays of every run, in plan order: ``[{connector: (n_steps + 1,) ndarray}, ...]``."""
    h = _step_size(exp, step_size)
    mod = _KIND_MODULES[exp.kind]
    return [mod.excite(exp, run, h) for run in mod.plan(exp, h)]


def _settling_loop(exp, sim, h):
    """The system's linear loop at ``h`` for the auto settle rule, or None (not asked for / no model)."""
    if getattr(exp.settings, "settle", "fixed") != "auto" or not hasattr(sim, "linear_loop"):
        return None
    try:
        return sim.linear_loop(h)
    except RotorcosimError as exc:
        rule = "settle_periods" if exp.kind == "multisine" else "settle_cycles/settle_s"
        warnings.warn(f"settle times from the {rule} rule only: no linear model ({exc})", stacklevel=3)
        return None


def _plan_with_loop(mod, exp, sim, h):
    """The runs, with settle times from the system's linear loop where the experiment asks for them."""
    loop = _settling_loop(exp, sim, h)
    return mod.plan(exp, h, loop=loop) if loop is not None else mod.plan(exp, h)


def _reduce_or_fail(mod, exp, run, series, h):
    try:
        return mod.reduce(exp, run, series, h)
    except RotorcosimError as exc:
        return RunFailure(run.index, str(exc))


def analyse(exp, time_series, *, step_size: float | None = None):
    """Analyse recorded runs (one dict of connector arrays per run, in plan order).

    Returns
    -------
    FrfEstimate or UnbalanceResponse
        Incomplete (``complete = False``) when some runs could not be analysed.
    """
    h = _step_size(exp, step_size)
    mod = _KIND_MODULES[exp.kind]
    runs = mod.plan(exp, h)
    if len(time_series) != len(runs):
        raise ExperimentError(
            f"{exp.source or 'experiment'}: {len(time_series)} time series given, the "
            f"experiment has {len(runs)} runs"
        )
    parts = [_reduce_or_fail(mod, exp, run, s, h) for run, s in zip(runs, time_series, strict=True)]
    return mod.combine(exp, runs, parts, h)


def _execute(exp, sim, h, run, keep_records=False):
    """One run on a worker: excite, simulate, reduce; ``(part, settling, records)``.

    Failures come back as :class:`RunFailure`. A stepped-sine run that fails the settle check is run again
    with its settle time doubled while the experiment allows (``stepped_sine.extended``); ``settling`` then
    records the settle time used, the extensions and the last change; a multisine run its settle time
    (``frequency_hz`` None) and whether it was periodic (None for the other kinds). ``records`` (only with
    ``keep_records`` and a run that succeeded, else None) is ``(run, {connector: (run.n_steps + 1,)
    ndarray})``: the inputs the run drove and the recorded outputs of its last simulation.
    """
    mod = _KIND_MODULES[exp.kind]
    extensions = 0
    while True:
        inputs = mod.excite(exp, run, h)
        try:
            series = sim(inputs, step_size=h, n_steps=run.n_steps, outputs=list(exp.outputs))
        except RotorcosimError as exc:
            return RunFailure(run.index, f"{run.label}: {exc}"), None, None
        try:
            part, change, settled = mod.reduce(exp, run, series, h), 0.0, True
        except NotSettled as exc:
            longer = None
            if hasattr(mod, "extended") and not exc.growing and extensions < exp.settings.max_extensions:
                longer = mod.extended(exp, run, h)
            if longer is not None:
                run, extensions = longer, extensions + 1
                continue
            reason = str(exc) if not extensions else f"{exc} (after {extensions} settle extensions)"
            part, change, settled = RunFailure(run.index, reason), exc.change, False
        except RotorcosimError as exc:
            return RunFailure(run.index, str(exc)), None, None
        records = None
        if keep_records and not isinstance(part, RunFailure):
            records = (run, {**{k: np.asarray(v, float) for k, v in inputs.items()},
                             **{k: np.asarray(series[k], float) for k in exp.outputs}})
        if run.frequency_hz is None and exp.kind != "multisine":
            return part, None, records
        return part, {"input": run.input, "frequency_hz": run.frequency_hz, "settle_s": run.settle_steps * h,
                      "extensions": extensions, "settled": settled, "last_change": change}, records


MAX_RECORD_BYTES = 2 * 2**30  # the records of every run are held by the client before they are written


def record_bytes(exp, runs) -> int:
    """Bytes the records of ``runs`` take as float64 on the client (time, driven inputs, outputs; planned
    lengths, before any settle extension)."""
    driven = len(exp.inputs) + 1 if exp.kind == "runup" else 1
    width = 1 + driven + len(exp.outputs)
    return 8 * width * sum(r.n_steps + 1 for r in runs)


def run_experiment(
    exp,
    sim,
    *,
    step_size: float | None = None,
    nyquist_hz: float | None = None,
    scheduler=None,
    progress: bool = True,
    n_workers: int | None = None,
):
    """Run every independent run of ``exp`` on ``sim`` (in parallel through Dask) and analyse them.

    Parameters
    ----------
    exp : Experiment
    sim : Simulator
        See :mod:`orchestrator.experiments.simulator`.
    step_size : float, keyword-only
        Communication step [s]; default ``exp.step_size``.
    nyquist_hz : float, keyword-only
        Nyquist frequency of a sampled component (in addition to ``exp.nyquist_hz``).
    scheduler, progress, n_workers : keyword-only
        As in :func:`orchestrator.sweep.map_points`.

    Returns
    -------
    FrfEstimate or UnbalanceResponse

    Raises
    ------
    ExperimentError
        The experiment cannot run (Nyquist, unknown connector, no step size).
    ExperimentIncomplete
        Some runs failed; ``.partial`` holds what succeeded, marked incomplete.
    """
    result, _ = _run(exp, sim, step_size=step_size, nyquist_hz=nyquist_hz, scheduler=scheduler,
                     progress=progress, n_workers=n_workers, keep_records=False)
    return result


def run_experiment_with_records(exp, sim, **kw):
    """:func:`run_experiment` (same keyword arguments) that also returns the raw records of the runs that
    succeeded.

    Returns
    -------
    (result, records)
        ``records``: list of ``(Run, {connector: (run.n_steps + 1,) ndarray})`` in plan order, the values at
        ``t_k = k * step_size``: every input the run drove and every output of the experiment.

    Raises
    ------
    ExperimentError
        As :func:`run_experiment`, and when the records of the planned runs would exceed
        :data:`MAX_RECORD_BYTES` (refused before anything runs).
    ExperimentIncomplete
        Some runs failed; ``.partial`` as for :func:`run_experiment`, ``.records`` those of the runs that
        succeeded.
    """
    return _run(exp, sim, keep_records=True, **kw)


def _run(exp, sim, *, step_size=None, nyquist_hz=None, scheduler=None, progress=True, n_workers=None,
         keep_records=False):
    h = _step_size(exp, step_size, sim)
    check_experiment(exp, step_size=h, nyquist_hz=nyquist_hz, simulator=sim)
    mod = _KIND_MODULES[exp.kind]
    n_runs = len(mod.plan(exp, h))  # the settle times change the runs' lengths, not their number
    with ThreadPoolExecutor(max_workers=1) as pool:
        # The settle planning (loop model, poles) runs while the workers start (seconds of process start-up
        # and imports, mostly waiting).
        planned = pool.submit(_plan_with_loop, mod, exp, sim, h)
        with open_scheduler(scheduler, n_runs, n_workers=n_workers) as where:
            runs = planned.result()
            if keep_records and record_bytes(exp, runs) > MAX_RECORD_BYTES:
                size = record_bytes(exp, runs) / 2**30
                raise ExperimentError(
                    f"{exp.source or 'experiment'}: the time series of its {len(runs)} runs would take "
                    f"{size:.3g} GiB, above the {MAX_RECORD_BYTES / 2**30:g} GiB limit of --time-series; "
                    "shorten the experiment (fewer runs, shorter settle or periods) or identify without it"
                )
            outcomes = map_points(
                partial(_execute, exp, sim, h, keep_records=keep_records),
                runs,
                scheduler=where,
                progress=progress,
                description=f"{exp.kind} runs",
                bundles=getattr(sim, "bundles", ()),  # the system's folder travels to workers elsewhere
                on_lost=lambda run, why: (RunFailure(run.index, f"{run.label}: {why}"), None, None),
            )
    parts = [part for part, _, _ in outcomes]
    records = [rec for _, _, rec in outcomes if rec is not None]
    result = mod.combine(exp, runs, parts, h)
    settling = tuple(info for _, info, _ in outcomes if info is not None)
    if settling:
        result = replace(result, settling=settling)
    if not result.complete:
        exc = ExperimentIncomplete(f"{exp.source or 'experiment'}: incomplete: {result.reason}", result)
        exc.records = records
        raise exc
    return result, records
