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
        _write_settling(Path(out_dir), exc.partial)
        exc.dataset = path
        raise
    path = write_dataset(Path(out_dir), result, **meta)
    _write_settling(Path(out_dir), result)
    return result, path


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
