"""Run an experiment and keep what it measured as a dataset, complete or not (``rotorcosim identify``)."""

from __future__ import annotations

from pathlib import Path

from orchestrator.dataset import write_dataset
from orchestrator.experiments.runner import ExperimentIncomplete, run_experiment

__all__ = ["identify"]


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
):
    """Run ``exp`` on ``sim`` and write the result to the dataset directory ``out_dir``.

    An experiment that fails midway still writes the runs that succeeded, with ``complete = false`` and the
    reason in ``dataset.toml``, and then raises :class:`ExperimentIncomplete` (so the CLI exits non-zero).

    Returns
    -------
    (result, Path)
        The :class:`~orchestrator.frf.FrfEstimate` / :class:`UnbalanceResponse` and the ``dataset.toml``.
    """
    meta = dict(
        system=exp.system, description=exp.description or f"{exp.kind} experiment", speed_rpm=exp.speed_rpm
    )
    try:
        result = run_experiment(
            exp,
            sim,
            step_size=step_size,
            nyquist_hz=nyquist_hz,
            scheduler=scheduler,
            progress=progress,
            n_workers=n_workers,
        )
    except ExperimentIncomplete as exc:
        path = write_dataset(Path(out_dir), exc.partial, **meta)
        exc.dataset = path
        raise
    return result, write_dataset(Path(out_dir), result, **meta)
