"""System-identification experiments, independent of the co-simulation that runs them.

An experiment (TOML file, :func:`load_experiment`) names system-level connectors to excite and to measure
and the signal; :func:`run_experiment` runs it against any *simulator* (see
:mod:`orchestrator.experiments.simulator`) and returns an :class:`~orchestrator.frf.FrfEstimate` or an
:class:`~orchestrator.experiments.runup.UnbalanceResponse`. Kinds: ``stepped_sine``, ``multisine``,
``chirp``, ``impact``, ``runup``. MIMO: one input is excited at a time, so one experiment yields the full
FRF matrix; every (input[, frequency]) run is independent and runs in parallel through Dask.
"""

from orchestrator.experiments.definition import (
    KINDS,
    OZ_IN_TO_KG_M,
    Experiment,
    load_experiment,
    parse_experiment,
)
from orchestrator.experiments.runner import (
    ExperimentIncomplete,
    analyse,
    check_experiment,
    frequencies_hz,
    plan,
    run_experiment,
    signals,
)
from orchestrator.experiments.runup import UnbalanceResponse
from orchestrator.experiments.simulator import DiscreteLtiSimulator, Simulator
from orchestrator.frf import FrfEstimate

__all__ = [
    "KINDS",
    "OZ_IN_TO_KG_M",
    "Experiment",
    "load_experiment",
    "parse_experiment",
    "ExperimentIncomplete",
    "run_experiment",
    "signals",
    "analyse",
    "plan",
    "check_experiment",
    "frequencies_hz",
    "UnbalanceResponse",
    "FrfEstimate",
    "DiscreteLtiSimulator",
    "Simulator",
]
