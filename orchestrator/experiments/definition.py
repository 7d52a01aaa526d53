"""Experiment files: TOML → frozen :class:`Experiment`.

An experiment file has an ``[experiment]`` table (kind, connectors, amplitude, step size) and one table named
after the kind with its settings; see ``docs/experiments.md`` for the format and examples. Every error names
the file, the line and the field (``exp.toml:12: stepped_sine.settle_cycles: must be > 0``).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError

__all__ = [
    "KINDS",
    "Experiment",
    "SteppedSineSettings",
    "MultisineSettings",
    "ChirpSettings",
    "ImpactSettings",
    "RunupSettings",
    "load_experiment",
    "parse_experiment",
    "OZ_IN_TO_KG_M",
]

KINDS = ("stepped_sine", "multisine", "chirp", "impact", "runup")

#: 1 oz·in of unbalance in kg·m (avoirdupois ounce 0.028349523125 kg, inch 0.0254 m).
OZ_IN_TO_KG_M = 0.028349523125 * 0.0254

_REQUIRED = object()


@dataclass(frozen=True)
class SteppedSineSettings:
    """One frequency per run; settle, then correlate over an integer number of periods.

    ``frequencies_hz`` [Hz]; a run settles for at least ``max(settle_cycles / f, settle_s)`` [s], then
    measures two successive windows of ``measure_cycles`` periods each (more if that is shorter than
    ``measure_s`` [s]: at high frequencies a longer window averages noise and quantization); the last one
    gives the estimate and
    the relative change between them must stay below ``settle_tolerance`` (otherwise: not settled /
    unstable).

    ``settle = "auto"`` (default) lengthens the settle time per frequency to what the loop's own poles need
    (:mod:`orchestrator.experiments.settling`, when the system has a linear model) and, if a run still fails
    the settle check, doubles it up to ``max_extensions`` times, never beyond ``max_settle_s``; the settle
    time used and whether the point settled are reported per point. ``settle = "fixed"`` keeps the rule
    above and no extension.
    """

    frequencies_hz: np.ndarray
    settle_cycles: float = 20.0
    settle_s: float = 0.0
    measure_cycles: int = 10
    settle_tolerance: float = 0.01
    measure_s: float = 0.0
    settle: str = "auto"
    max_settle_s: float = 30.0
    max_extensions: int = 2


@dataclass(frozen=True)
class MultisineSettings:
    """Schroeder-phase periodic multisine on exact bins of period ``1 / frequency_resolution_hz``.

    ``settle = "auto"`` (default) settles each input's run at least as many periods as the loop's own poles
    need (:func:`orchestrator.experiments.settling.settle_periods`, when the system has a linear model),
    ``settle_periods`` being the floor and ``max_settle_s`` [s] the ceiling; the periods used and whether
    the run was periodic are reported per run. ``settle = "fixed"``: ``settle_periods`` as given.
    """

    f_min_hz: float
    f_max_hz: float
    frequency_resolution_hz: float
    lines: int | None = None  # at most this many excited bins (None: every bin in the band)
    spacing: str = "linear"  # "linear" | "log": how the excited bins are picked when ``lines``
    settle_periods: int = 2
    periods: int = 4
    settle_tolerance: float = 0.01
    settle: str = "auto"
    max_settle_s: float = 30.0


@dataclass(frozen=True)
class ChirpSettings:
    """Periodic swept sine (scipy.signal.chirp) of ``sweep_s`` seconds, repeated; H1 on exact bins."""

    f_start_hz: float
    f_stop_hz: float
    sweep_s: float
    method: str = "linear"  # "linear" | "logarithmic"
    settle_periods: int = 1
    periods: int = 3
    settle_tolerance: float = 0.01


@dataclass(frozen=True)
class ImpactSettings:
    """Half-sine force pulses of width ``width_s`` [s], ``hits`` records of ``record_s`` [s] each."""

    width_s: float
    record_s: float
    hits: int = 5
    f_max_hz: float | None = None  # default: 1 / width_s (the pulse spectrum's usable band)
    decay_tolerance: float = 0.001  # |y| in the last 5 % of a record must stay below this share of its peak


@dataclass(frozen=True)
class RunupSettings:
    """Speed ramp with a rotating unbalance force ``m e Omega^2`` at ``force_inputs``.

    The speed is held at ``speed_start_hz`` for ``settle_s``, ramped linearly to ``speed_stop_hz`` over
    ``ramp_s`` and held again for ``settle_s``; the 1X component of each output is tracked and reported at
    ``points`` speeds. ``force_inputs`` = [Fx] or [Fx, Fy] (Fy lags Fx by 90 deg: forward whirl).
    """

    speed_input: str
    force_inputs: tuple[str, ...]
    unbalance_kg_m: float
    speed_start_hz: float
    speed_stop_hz: float
    ramp_s: float
    settle_s: float = 0.5
    points: int = 50
    tracking_bandwidth_hz: float | None = None  # default: speed_start_hz / 2
    speed_units: str = "rad/s"  # unit of the speed connector: "rad/s" | "rpm" | "hz"


@dataclass(frozen=True, eq=False)
class Experiment:
    """A system-identification experiment, independent of the simulator it runs against.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    inputs : tuple of str
        System-level input connectors excited one at a time (for ``runup``: the force inputs).
    outputs : tuple of str
        System-level output connectors measured.
    amplitude : tuple of float
        Excitation level per input, in the input's units: peak of the sine (stepped_sine, chirp), RMS of
        the sum (multisine), peak force of the pulse (impact); unused by runup.
    settings : kind-specific settings dataclass.
    step_size : float or None
        Communication step [s] the experiment is designed for (may be given at run time instead).
    nyquist_hz : float or None
        Nyquist frequency of a sampled component of the system; no excitation may reach it.
    units, system, description : str
        Informational, copied into datasets.
    source : str
        The file the experiment was read from ('' if built in code).
    """

    kind: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    amplitude: tuple[float, ...]
    settings: object
    step_size: float | None = None
    nyquist_hz: float | None = None
    units: str = ""
    system: str = ""
    description: str = ""
    speed_rpm: float = 0.0
    source: str = ""


class _Table:
    """Typed access to one TOML table with errors naming file, line and field."""

    def __init__(self, data: dict, name: str, file: str, text: str):
        self.data, self.name, self.file, self.text = data, name, file, text
        self.used: set[str] = set()

    def error(self, key: str | None, message: str) -> DefinitionError:
        field_name = f"{self.name}.{key}" if key else self.name
        line = _line_of(self.text, self.name, key)
        where = f"{self.file}:{line}" if line else self.file
        return DefinitionError(where, field_name, message)

    def get(self, key, default=_REQUIRED):
        self.used.add(key)
        if key not in self.data:
            if default is _REQUIRED:
                raise self.error(key, "missing (required)")
            return default
        return self.data[key]

    def number(self, key, default=_REQUIRED, *, positive=False, nonnegative=False, integer=False):
        value = self.get(key, default)
        if value is None or (value is default and default is not _REQUIRED):
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, f"must be a finite number, got {value!r}")
        if integer and int(value) != value:
            raise self.error(key, f"must be an integer, got {value!r}")
        if positive and not value > 0:
            raise self.error(key, f"must be > 0, got {value!r}")
        if nonnegative and value < 0:
            raise self.error(key, f"must be >= 0, got {value!r}")
        return int(value) if integer else float(value)

    def string(self, key, default=_REQUIRED, *, choices=None):
        value = self.get(key, default)
        if value is default and default is not _REQUIRED:
            return value
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {value!r}")
        if choices and value not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def names(self, key, default=_REQUIRED):
        value = self.get(key, default)
        if value is default and default is not _REQUIRED:
            return value
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
            raise self.error(key, "must be a connector name or a non-empty list of connector names")
        if len(set(value)) != len(value):
            raise self.error(key, "lists a connector twice")
        return tuple(value)

    def check_unknown(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise self.error(unknown[0], f"unknown field (known: {', '.join(sorted(self.used))})")


def _line_of(text: str, table: str, key: str | None) -> int | None:
    """Line number (1-based) of ``key = ...`` inside ``[table]`` (or of the header), None if not found."""
    lines = text.splitlines()
    header = re.compile(r"^\s*\[\s*" + re.escape(table) + r"\s*\]\s*(#.*)?$")
    start = next((i for i, ln in enumerate(lines) if header.match(ln)), None)
    if start is None:
        return None
    if key is None:
        return start + 1
    pattern = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
    for i in range(start + 1, len(lines)):
        if re.match(r"^\s*\[", lines[i]):
            break
        if pattern.match(lines[i]):
            return i + 1
    return start + 1


def load_experiment(path) -> Experiment:
    """Read an experiment TOML file.

    Raises
    ------
    DefinitionError
        Unreadable TOML (with line and column), missing or invalid fields (with line and field).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DefinitionError(path, None, f"cannot read experiment file: {exc.strerror}") from None
    return parse_experiment(text, file=str(path))


def parse_experiment(text: str, *, file: str = "<experiment>") -> Experiment:
    """Parse the text of an experiment file; see :func:`load_experiment`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DefinitionError(file, None, f"invalid TOML: {exc}") from None
    if "experiment" not in data or not isinstance(data["experiment"], dict):
        raise DefinitionError(file, "experiment", "missing [experiment] table")
    top = _Table(data["experiment"], "experiment", file, text)
    kind = top.string("kind", choices=KINDS)
    others = sorted(set(data) - {"experiment", kind})
    if others:
        raise DefinitionError(
            f"{file}:{_line_of(text, others[0], None) or ''}".rstrip(":"),
            others[0],
            f"unexpected table for an experiment of kind {kind!r}",
        )
    if kind not in data or not isinstance(data[kind], dict):
        raise DefinitionError(file, kind, f"missing [{kind}] table with the settings of the experiment")
    sect = _Table(data[kind], kind, file, text)
    settings = _PARSERS[kind](sect)
    sect.check_unknown()

    outputs = top.names("outputs")
    if kind == "runup":
        inputs = settings.force_inputs
        amplitude = tuple(0.0 for _ in inputs)
    else:
        inputs = top.names("inputs")
        amplitude = _amplitudes(top, len(inputs))
    step_size = top.number("step_size", None, positive=True)
    nyquist_hz = top.number("nyquist_hz", None, positive=True)
    exp = Experiment(
        kind=kind,
        inputs=inputs,
        outputs=outputs,
        amplitude=amplitude,
        settings=settings,
        step_size=step_size,
        nyquist_hz=nyquist_hz,
        units=top.string("units", ""),
        system=top.string("system", ""),
        description=top.string("description", ""),
        speed_rpm=top.number("speed_rpm", 0.0, nonnegative=True),
        source=file,
    )
    top.check_unknown()
    return exp


def _amplitudes(top: _Table, n: int) -> tuple[float, ...]:
    value = top.get("amplitude")
    values = value if isinstance(value, list) else [value]
    if len(values) == 1:
        values = values * n
    if len(values) != n:
        raise top.error("amplitude", f"needs one value or one per input ({n}), got {len(values)}")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise top.error("amplitude", f"must be finite numbers > 0, got {v!r}")
    return tuple(float(v) for v in values)


def _frequency_list(t: _Table) -> np.ndarray:
    value = t.get("frequencies_hz")
    if isinstance(value, dict):
        sub = _Table(value, t.name, t.file, t.text)
        sub.error = lambda key, msg: t.error("frequencies_hz", f"{key}: {msg}" if key else msg)
        start = sub.number("start", positive=True)
        stop = sub.number("stop", positive=True)
        points = sub.number("points", positive=True, integer=True)
        spacing = sub.string("spacing", "log", choices=("log", "linear"))
        sub.check_unknown()
        if stop <= start or points < 2:
            raise t.error("frequencies_hz", "needs stop > start and points >= 2")
        f = np.geomspace(start, stop, points) if spacing == "log" else np.linspace(start, stop, points)
    elif isinstance(value, list) and value:
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise t.error("frequencies_hz", "must be a list of numbers or {start, stop, points, spacing}")
        f = np.asarray(value, float)
    else:
        raise t.error("frequencies_hz", "must be a list of numbers or {start, stop, points, spacing}")
    if not np.all(np.isfinite(f)) or np.any(f <= 0) or np.any(np.diff(f) <= 0):
        raise t.error("frequencies_hz", "must be finite, > 0 and strictly increasing")
    return f


def _stepped_sine(t: _Table) -> SteppedSineSettings:
    return SteppedSineSettings(
        frequencies_hz=_frequency_list(t),
        settle_cycles=t.number("settle_cycles", 20.0, nonnegative=True),
        settle_s=t.number("settle_s", 0.0, nonnegative=True),
        measure_cycles=t.number("measure_cycles", 10, positive=True, integer=True),
        settle_tolerance=t.number("settle_tolerance", 0.01, positive=True),
        measure_s=t.number("measure_s", 0.0, nonnegative=True),
        settle=t.string("settle", "auto", choices=("auto", "fixed")),
        max_settle_s=t.number("max_settle_s", 30.0, positive=True),
        max_extensions=t.number("max_extensions", 2, nonnegative=True, integer=True),
    )


def _band(t: _Table, lo: str, hi: str) -> tuple[float, float]:
    f0, f1 = t.number(lo, positive=True), t.number(hi, positive=True)
    if f1 <= f0:
        raise t.error(hi, f"must be greater than {lo} ({f0})")
    return f0, f1


def _multisine(t: _Table) -> MultisineSettings:
    f0, f1 = _band(t, "f_min_hz", "f_max_hz")
    return MultisineSettings(
        f_min_hz=f0,
        f_max_hz=f1,
        frequency_resolution_hz=t.number("frequency_resolution_hz", positive=True),
        lines=t.number("lines", None, positive=True, integer=True),
        spacing=t.string("spacing", "linear", choices=("linear", "log")),
        settle_periods=t.number("settle_periods", 2, nonnegative=True, integer=True),
        periods=_periods(t),
        settle_tolerance=t.number("settle_tolerance", 0.01, positive=True),
        settle=t.string("settle", "auto", choices=("auto", "fixed")),
        max_settle_s=t.number("max_settle_s", 30.0, positive=True),
    )


def _periods(t: _Table) -> int:
    n = t.number("periods", 4 if t.name == "multisine" else 3, positive=True, integer=True)
    if n < 2:
        raise t.error("periods", "must be >= 2 (the settling check compares the first and last period)")
    return n


def _chirp(t: _Table) -> ChirpSettings:
    f0, f1 = _band(t, "f_start_hz", "f_stop_hz")
    return ChirpSettings(
        f_start_hz=f0,
        f_stop_hz=f1,
        sweep_s=t.number("sweep_s", positive=True),
        method=t.string("method", "linear", choices=("linear", "logarithmic")),
        settle_periods=t.number("settle_periods", 1, nonnegative=True, integer=True),
        periods=_periods(t),
        settle_tolerance=t.number("settle_tolerance", 0.01, positive=True),
    )


def _impact(t: _Table) -> ImpactSettings:
    width = t.number("width_s", positive=True)
    record = t.number("record_s", positive=True)
    if record <= 2 * width:
        raise t.error("record_s", f"must be longer than twice the pulse width ({2 * width} s)")
    return ImpactSettings(
        width_s=width,
        record_s=record,
        hits=t.number("hits", 5, positive=True, integer=True),
        f_max_hz=t.number("f_max_hz", None, positive=True),
        decay_tolerance=t.number("decay_tolerance", 0.001, positive=True),
    )


def _runup(t: _Table) -> RunupSettings:
    has_kg = "unbalance_kg_m" in t.data
    has_oz = "unbalance_oz_in" in t.data
    if has_kg == has_oz:
        raise t.error("unbalance_kg_m", "give exactly one of unbalance_kg_m or unbalance_oz_in")
    if has_kg:
        unbalance = t.number("unbalance_kg_m", positive=True)
    else:
        unbalance = t.number("unbalance_oz_in", positive=True) * OZ_IN_TO_KG_M
    force_inputs = t.names("force_inputs")
    if len(force_inputs) > 2:
        raise t.error("force_inputs", "takes one (Fx) or two (Fx, Fy) connectors")
    s0, s1 = _band(t, "speed_start_hz", "speed_stop_hz")
    return RunupSettings(
        speed_input=t.names("speed_input")[0],
        force_inputs=force_inputs,
        unbalance_kg_m=unbalance,
        speed_start_hz=s0,
        speed_stop_hz=s1,
        ramp_s=t.number("ramp_s", positive=True),
        settle_s=t.number("settle_s", 0.5, nonnegative=True),
        points=t.number("points", 50, positive=True, integer=True),
        tracking_bandwidth_hz=t.number("tracking_bandwidth_hz", None, positive=True),
        speed_units=t.string("speed_units", "rad/s", choices=("rad/s", "rpm", "hz")),
    )


_PARSERS = {
    "stepped_sine": _stepped_sine,
    "multisine": _multisine,
    "chirp": _chirp,
    "impact": _impact,
    "runup": _runup,
}
