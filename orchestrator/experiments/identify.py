"""Run an experiment and keep what it measured as a dataset, complete or not (``rotorcosim identify``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.dataset import write_dataset, write_timeseries_dataset
from orchestrator.experiments.runner import (
    ExperimentIncomplete,
    _step_size,
    run_experiment,
    run_experiment_with_records,
)

__all__ = ["identify", "TIME_SERIES_FOLDER"]

TIME_SERIES_FOLDER = "timeseries"  # the records' dataset, inside the FRF dataset's folder


def identify(
    exp,
    sim,
    out_dir,
    *,
    step_size: float | None = None,
    nyquist_hz: float | None = None,
    scheduler=None,
    progress: bool = True,
    n_workers: int | None = None,
    time_series: bool = False,
    units=None,
):
    """Run ``exp`` on ``sim`` and write the result to the dataset directory ``out_dir``.

    An experiment that fails midway still writes the runs that succeeded, with ``complete = false`` and the
    reason in ``dataset.toml``, and then raises :class:`ExperimentIncomplete` (so the CLI exits non-zero).

    ``time_series``: also write the raw records of the runs that succeeded as a ``kind = "timeseries"``
    dataset in ``out_dir/timeseries/`` (one CSV per run: ``time_s`` [s], the inputs the run drove, the
    experiment's outputs, at every communication step from t = 0; ``units`` {connector: unit} goes into its
    ``dataset.toml``); ``ExperimentIncomplete.time_series`` is then its ``dataset.toml``.

    Returns
    -------
    (result, Path)
        The :class:`~orchestrator.frf.FrfEstimate` / :class:`UnbalanceResponse` and the ``dataset.toml``.
    """
    meta = dict(
        system=exp.system, description=exp.description or f"{exp.kind} experiment", speed_rpm=exp.speed_rpm
    )
    kw = dict(step_size=step_size, nyquist_hz=nyquist_hz, scheduler=scheduler, progress=progress,
              n_workers=n_workers)
    records = None
    try:
        if time_series:
            result, records = run_experiment_with_records(exp, sim, **kw)
        else:
            result = run_experiment(exp, sim, **kw)
    except ExperimentIncomplete as exc:
        path = write_dataset(Path(out_dir), exc.partial, **meta)
        _write_settling(Path(out_dir), exc.partial)
        exc.dataset = path
        if time_series:
            exc.time_series = _write_records(Path(out_dir), exc.records, _step_size(exp, step_size, sim),
                                             meta, units, complete=False, reason=exc.partial.reason)
        raise
    path = write_dataset(Path(out_dir), result, **meta)
    _write_settling(Path(out_dir), result)
    if time_series:
        _write_records(Path(out_dir), records, _step_size(exp, step_size, sim), meta, units)
    return result, path


def _write_records(out_dir: Path, records, h: float, meta: dict, units, *, complete=True, reason=""):
    """The runs' records as the time-series dataset ``out_dir/timeseries/`` (one file per run)."""
    files = []
    for run, columns in records:
        name = f"run_{run.index:03d}_{run.input or 'run'}"
        if run.frequency_hz is not None:
            name += f"_{run.frequency_hz:.6g}Hz"
        t = np.arange(run.n_steps + 1) * h
        files.append((name.replace("/", "_") + ".csv", run.input, {"time_s": t, **columns}))
    return write_timeseries_dataset(out_dir / TIME_SERIES_FOLDER, files, **{**meta, "description":
                                    f"{meta['description']}: the records of the runs"},
                                    units=units, complete=complete, reason=reason)


def _write_settling(out_dir: Path, result) -> None:
    """``settling.csv`` beside the dataset: per stepped-sine point (multisine run) the settle time used and
    whether it settled."""
    rows = getattr(result, "settling", ())
    if not rows:
        return
    lines = ["input,frequency_hz,settle_s,extensions,settled,last_change"]
    # A multisine run excites a band, not one frequency: its frequency_hz cell is empty.
    lines += [f"{r['input']},{'' if r['frequency_hz'] is None else format(r['frequency_hz'], '.9g')},"
              f"{r['settle_s']:.9g},{r['extensions']},{str(r['settled']).lower()},{r['last_change']:.6g}"
              for r in rows]
    (out_dir / "settling.csv").write_text("\n".join(lines) + "\n")
