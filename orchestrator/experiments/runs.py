"""Independent simulation runs of an experiment, and the record of one that failed.

Every experiment kind turns an :class:`~orchestrator.experiments.definition.Experiment` into a tuple of
:class:`Run` (one per excited input, and for stepped sine one per frequency too). Runs hold no signal arrays:
the worker that executes a run generates its excitation, so that only small objects travel to Dask workers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrator.errors import ExperimentError

__all__ = ["Run", "RunFailure", "NotSettled", "check_series", "check_level_drift"]


class NotSettled(ExperimentError):
    """The response still changed between the two measurement windows; ``change`` is that change (relative).

    ``growing``: the non-harmonic part grew from one window to the next (an unstable loop, which no longer
    settle time cures).
    """

    def __init__(self, message: str, change: float, *, growing: bool = False):
        super().__init__(message)
        self.change = float(change)
        self.growing = bool(growing)


@dataclass(frozen=True)
class Run:
    """One simulation of an experiment.

    Attributes
    ----------
    index : int
        Position in the experiment's plan.
    input : str
        The excited input connector ('' when the run drives several, as a run-up does).
    n_steps : int
        Number of communication steps; the run has ``n_steps + 1`` samples at ``t_k = k * step_size``.
    frequency_hz : float or None
        Excitation frequency of a stepped-sine run [Hz].
    settle_steps : int
        Steps of the run spent settling before the measurement windows (stepped sine) or the analysed
        periods (multisine, chirp); 0 otherwise.
    """

    index: int
    input: str
    n_steps: int
    frequency_hz: float | None = None
    settle_steps: int = 0

    @property
    def label(self) -> str:
        f = f" at {self.frequency_hz:.6g} Hz" if self.frequency_hz is not None else ""
        return f"{self.input or 'run'}{f}"


@dataclass(frozen=True)
class RunFailure:
    """A run that could not be analysed; ``reason`` is one line naming the run and the cause."""

    index: int
    reason: str


def check_series(series: dict, names, n_samples: int, label: str) -> None:
    """Raise :class:`ExperimentError` if a series is missing, of the wrong length or not finite."""
    for name in names:
        if name not in series:
            raise ExperimentError(f"{label}: the simulator returned no values for output {name!r}")
        x = np.asarray(series[name])
        if x.shape != (n_samples,):
            raise ExperimentError(f"{label}: output {name!r} has shape {x.shape}, expected ({n_samples},)")
        if not np.all(np.isfinite(x)):
            k = int(np.argmin(np.isfinite(x)))
            raise ExperimentError(
                f"{label}: output {name!r} is not finite from sample {k} on (unstable loop?)"
            )


def check_level_drift(
    mean_first, mean_last, *, allowance, scale: float, tolerance: float, label: str
) -> None:
    """Raise :class:`ExperimentError` if the mean level of the outputs moves between two windows.

    A loop running away slowly (an integrator winding up, a marginally stable mode) shows as a drift of
    the level, which neither the harmonic nor the spread of the residual reveals.

    Parameters
    ----------
    mean_first, mean_last : (n_out,) ndarray
        Mean of each output over the two windows.
    allowance : (n_out,) ndarray or float
        Change that noise alone explains.
    scale : float
        Size of the response the change is compared with (harmonic amplitude or level, whichever larger).
    tolerance : float
        Allowed relative change.
    """
    step = np.abs(np.asarray(mean_last) - np.asarray(mean_first))
    drift = np.linalg.norm(np.maximum(step - allowance, 0.0))
    if drift > tolerance * scale:
        # Not a NotSettled: a level running away looks smaller against its own growing mean in a longer
        # run, so a longer settle would hide it rather than cure it.
        raise ExperimentError(
            f"{label}: response drifts, its mean level moves by {np.linalg.norm(step):.3g} between two "
            f"successive windows (more than {100 * tolerance:.3g} % of {scale:.3g}): unstable loop (e.g. an "
            "integrator running away), or settle longer"
        )
