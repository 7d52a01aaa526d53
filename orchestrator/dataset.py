"""Measured datasets: a directory with ``dataset.toml`` and CSV files (format: docs/data-formats.md).

``dataset.toml``::

    [experiment]
    kind = "frf"              # "frf" | "timeseries" | "unbalance_response"
    system = "hmbtr"
    speed_rpm = 0.0
    description = "closed-loop stepped sine, perturbation added to the controller output"
    complete = true           # false when the experiment failed midway; `reason` then says why
    reason = ""
    averages = 16             # optional: averages behind each FRF line (noise floor from the coherence)
    noise_relative = 0.01     # optional: declared RMS relative complex error of each FRF line

    [[channels]]
    input = "exc_NDE_x"       # frf: the excited input; timeseries / unbalance_response: optional
    output = "y_NDE_x"        # frf, unbalance_response: the measured output; timeseries: optional
    file = "nde_to_nde.csv"
    units = "V/V"             # timeseries: a string or a table {connector = "unit"}

CSV files: FRF ``frequency_hz, magnitude_db, phase_deg[, coherence]`` or ``frequency_hz, real, imag[,
coherence]`` (phase in degrees, wrapped or unwrapped: both give the same complex value); time series
``time_s`` then one column per connector; unbalance response ``speed_hz, amplitude_m, phase_deg``. Lines
starting with ``#`` are comments. Every error names the file, the line and the column.
"""

from __future__ import annotations

import math
import re
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from orchestrator.errors import DatasetError
from orchestrator.experiments.runup import UnbalanceResponse
from orchestrator.frf import FrfEstimate, magnitude_db, phase_deg

__all__ = [
    "DATASET_KINDS",
    "FrfChannel",
    "TimeseriesChannel",
    "UnbalanceChannel",
    "Dataset",
    "IncompleteDatasetWarning",
    "read_dataset",
    "write_dataset",
    "write_timeseries_dataset",
]

DATASET_KINDS = ("frf", "timeseries", "unbalance_response")
_MIN_POINTS = 3


class IncompleteDatasetWarning(UserWarning):
    """The dataset was written by an experiment that failed midway (``complete = false``)."""


def _frozen(a, dtype=float):
    a = np.array(a, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class FrfChannel:
    """One measured FRF: ``H`` (n_f,) complex at ``frequency_hz`` (n_f,) [Hz]; coherence NaN if absent."""

    input: str
    output: str
    file: str
    units: str
    frequency_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray


@dataclass(frozen=True, eq=False)
class TimeseriesChannel:
    """One time-series file: ``time_s`` (n,) [s] and ``columns`` {connector: (n,) ndarray}."""

    file: str
    units: Mapping[str, str]
    time_s: np.ndarray
    columns: Mapping[str, np.ndarray]
    input: str = ""
    output: str = ""


@dataclass(frozen=True, eq=False)
class UnbalanceChannel:
    """Unbalance response of one plane: amplitude [m] and phase [deg] vs speed [Hz]."""

    output: str
    file: str
    units: str
    speed_hz: np.ndarray
    amplitude_m: np.ndarray
    phase_deg: np.ndarray
    input: str = ""


@dataclass(frozen=True, eq=False)
class Dataset:
    """A dataset as read from disk.

    Attributes
    ----------
    kind : str
        One of :data:`DATASET_KINDS`.
    channels : tuple
        :class:`FrfChannel`, :class:`TimeseriesChannel` or :class:`UnbalanceChannel`, in file order.
    complete : bool
        False for the output of an experiment that failed midway; ``reason`` says why.
    """

    kind: str
    channels: tuple
    system: str = ""
    speed_rpm: float = 0.0
    description: str = ""
    complete: bool = True
    reason: str = ""
    path: str = ""
    extra: dict = field(default_factory=dict)
    averages: int | None = None  # averages behind each FRF line (noise floor from coherence)
    noise_relative: float | None = None  # declared RMS relative complex error of each FRF line

    def frf_estimate(self) -> FrfEstimate:
        """The FRF channels as one matrix (inputs/outputs in order of appearance; missing pairs NaN).

        Raises
        ------
        DatasetError
            Not an FRF dataset, or channels on different frequency grids.
        """
        if self.kind != "frf":
            raise DatasetError(f"{self.path}: dataset kind is {self.kind!r}, not 'frf'")
        inputs = list(dict.fromkeys(c.input for c in self.channels))
        outputs = list(dict.fromkeys(c.output for c in self.channels))
        ref = self.channels[0]
        f = ref.frequency_hz
        H = np.full((f.size, len(outputs), len(inputs)), np.nan, complex)
        coh = np.full(H.shape, np.nan)
        for c in self.channels:
            if c.frequency_hz.shape != f.shape or not np.allclose(c.frequency_hz, f, rtol=1e-9, atol=0):
                raise DatasetError(
                    f"{Path(self.path) / c.file}: frequency grid differs from that of "
                    f"{ref.file}; an FRF matrix needs one grid"
                )
            i, j = outputs.index(c.output), inputs.index(c.input)
            H[:, i, j], coh[:, i, j] = c.H, c.coherence
        return FrfEstimate(
            f,
            H,
            coh,
            tuple(inputs),
            tuple(outputs),
            units=ref.units,
            kind="dataset",
            complete=self.complete,
            reason=self.reason,
        )

    def unbalance_response(self, *, unbalance_kg_m: float = float("nan")) -> UnbalanceResponse:
        """The unbalance channels as one :class:`UnbalanceResponse` (common speed grid required)."""
        if self.kind != "unbalance_response":
            raise DatasetError(f"{self.path}: dataset kind is {self.kind!r}, not 'unbalance_response'")
        ref = self.channels[0]
        cols = []
        for c in self.channels:
            if c.speed_hz.shape != ref.speed_hz.shape or not np.allclose(c.speed_hz, ref.speed_hz, rtol=1e-9):
                raise DatasetError(f"{Path(self.path) / c.file}: speed grid differs from that of {ref.file}")
            cols.append(c.amplitude_m * np.exp(1j * np.radians(c.phase_deg)))
        return UnbalanceResponse(
            ref.speed_hz,
            np.column_stack(cols),
            tuple(c.output for c in self.channels),
            unbalance_kg_m,
            complete=self.complete,
            reason=self.reason,
        )


# ----------------------------------------------------------------------------------------------- writing


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _write_csv(path: Path, header: list[str], columns: list[np.ndarray]) -> None:
    rows = np.column_stack(columns)
    with path.open("w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(header) + "\n")
        for row in rows:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")


def write_dataset(
    directory,
    result,
    *,
    system: str = "",
    description: str = "",
    speed_rpm: float = 0.0,
    units=None,
    frf_format: str = "db",
) -> Path:
    """Write an FRF estimate, an unbalance response or time series as a dataset directory.

    Parameters
    ----------
    directory : path-like
        Created if needed; existing files of the same names are overwritten.
    result : FrfEstimate, UnbalanceResponse or Mapping[str, ndarray]
        A mapping is a time series and must hold ``"time_s"`` [s] and one array per connector.
    system, description, speed_rpm : keyword-only
        Copied into ``[experiment]``.
    units : str or Mapping[str, str], keyword-only
        Units of the channels (default: the estimate's units; ``"m"`` for an unbalance response).
    frf_format : "db" or "complex", keyword-only
        FRF columns ``magnitude_db, phase_deg`` (unwrapped) or ``real, imag``.

    Returns
    -------
    Path
        The ``dataset.toml`` written.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    complete, reason = True, ""
    channels = []
    if isinstance(result, FrfEstimate):
        kind = "frf"
        complete, reason = result.complete, result.reason
        if not np.all(np.isfinite(result.H)):
            raise DatasetError(f"{directory}: cannot write an FRF with non-finite values")
        for i, out in enumerate(result.outputs):
            for j, inp in enumerate(result.inputs):
                name = f"{_safe(out)}__{_safe(inp)}.csv"
                H = result.H[:, i, j]
                form = frf_format
                if form == "db" and np.any(H == 0):
                    form = "complex"  # 0 has no finite dB value; real/imag keeps it exact
                if form == "db":
                    header, cols = (
                        ["frequency_hz", "magnitude_db", "phase_deg"],
                        [magnitude_db(H), phase_deg(H)],
                    )
                elif form == "complex":
                    header, cols = ["frequency_hz", "real", "imag"], [H.real, H.imag]
                else:
                    raise ValueError(f"frf_format must be 'db' or 'complex', got {frf_format!r}")
                coh = result.coherence[:, i, j]
                if np.all(np.isfinite(coh)):
                    header, cols = header + ["coherence"], cols + [coh]
                _write_csv(directory / name, header, [result.frequency_hz, *cols])
                channels.append(
                    {"input": inp, "output": out, "file": name, "units": _unit_of(units, out, result.units)}
                )
    elif isinstance(result, UnbalanceResponse):
        kind = "unbalance_response"
        complete, reason = result.complete, result.reason
        for i, out in enumerate(result.outputs):
            name = f"unbalance_{_safe(out)}.csv"
            _write_csv(
                directory / name,
                ["speed_hz", "amplitude_m", "phase_deg"],
                [result.speed_hz, result.amplitude_m[:, i], result.phase_deg[:, i]],
            )
            channels.append({"output": out, "file": name, "units": _unit_of(units, out, "m")})
    elif isinstance(result, Mapping):
        kind = "timeseries"
        if "time_s" not in result:
            raise DatasetError(f"{directory}: a time series needs a 'time_s' entry")
        names = [k for k in result if k != "time_s"]
        _write_csv(
            directory / "timeseries.csv",
            ["time_s", *names],
            [np.asarray(result["time_s"], float), *(np.asarray(result[k], float) for k in names)],
        )
        table = {k: _unit_of(units, k, "") for k in names}
        channels.append({"file": "timeseries.csv", "units": table})
    else:
        raise TypeError(f"cannot write a dataset from {type(result).__name__}")
    return _write_toml(directory, kind, channels, system=system, description=description, speed_rpm=speed_rpm,
                       complete=complete, reason=reason)


def write_timeseries_dataset(
    directory,
    files,
    *,
    system: str = "",
    description: str = "",
    speed_rpm: float = 0.0,
    units=None,
    complete: bool = True,
    reason: str = "",
) -> Path:
    """Write several time-series files (one per run of an experiment) as one ``kind = "timeseries"`` dataset.

    Parameters
    ----------
    directory : path-like
        Created if needed; existing files of the same names are overwritten.
    files : sequence of (name, input, Mapping[str, ndarray])
        Per file: its CSV name, the excited system input ('' if none; written as the channel's ``input``)
        and the columns, ``"time_s"`` [s] first or not, then one (n,) array per connector.
    system, description, speed_rpm : keyword-only
        Copied into ``[experiment]``.
    units : Mapping[str, str], keyword-only
        Unit of each connector (missing ones are written as ""), as the channel's ``units`` table.
    complete, reason : keyword-only
        ``complete = false`` and why, for the records of an experiment that failed midway.

    Returns
    -------
    Path
        The ``dataset.toml`` written.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    channels = []
    for name, inp, columns in files:
        if "time_s" not in columns:
            raise DatasetError(f"{directory / name}: a time series needs a 'time_s' entry")
        names = [k for k in columns if k != "time_s"]
        _write_csv(directory / name, ["time_s", *names],
                   [np.asarray(columns["time_s"], float), *(np.asarray(columns[k], float) for k in names)])
        channel = {"file": name, "units": {k: _unit_of(units, k, "") for k in names}}
        if inp:
            channel = {"input": inp, **channel}
        channels.append(channel)
    return _write_toml(directory, "timeseries", channels, system=system, description=description,
                       speed_rpm=speed_rpm, complete=complete, reason=reason)


def _write_toml(directory: Path, kind: str, channels: list, *, system, description, speed_rpm, complete,
                reason) -> Path:
    """``directory/dataset.toml`` with the ``[experiment]`` table and the ``[[channels]]``; its path."""
    doc = {
        "experiment": {
            "kind": kind,
            "system": system,
            "speed_rpm": float(speed_rpm),
            "description": description,
            "complete": bool(complete),
            "reason": reason,
        },
        "channels": channels,
    }
    path = directory / "dataset.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


def _unit_of(units, name: str, default: str) -> str:
    if isinstance(units, Mapping):
        return str(units.get(name, default))
    return default if units is None else str(units)


# ----------------------------------------------------------------------------------------------- reading


def _channel_line(text: str, index: int, key: str | None) -> int | None:
    """1-based line of ``key`` in the ``index``-th ``[[channels]]`` block (or of its header)."""
    lines = text.splitlines()
    headers = [i for i, ln in enumerate(lines) if re.match(r"^\s*\[\[\s*channels\s*\]\]", ln)]
    if index >= len(headers):
        return None
    start = headers[index]
    if key is not None:
        for i in range(start + 1, len(lines)):
            if re.match(r"^\s*\[", lines[i]):
                break
            if re.match(r"^\s*" + re.escape(key) + r"\s*=", lines[i]):
                return i + 1
    return start + 1


def _experiment_line(text: str, key: str) -> int | None:
    lines = text.splitlines()
    inside = False
    for i, ln in enumerate(lines):
        if re.match(r"^\s*\[", ln):
            inside = re.match(r"^\s*\[\s*experiment\s*\]", ln) is not None
        elif inside and re.match(r"^\s*" + re.escape(key) + r"\s*=", ln):
            return i + 1
    return None


class _Toml:
    def __init__(self, path: Path, text: str):
        self.path, self.text = path, text

    def fail(self, line: int | None, field: str, message: str) -> DatasetError:
        where = f"{self.path}:{line}" if line else str(self.path)
        return DatasetError(f"{where}: {field}: {message}")


def read_dataset(
    directory, *, known_inputs=None, known_outputs=None, expected_units=None, min_points: int = _MIN_POINTS
) -> Dataset:
    """Read and validate a dataset directory.

    Parameters
    ----------
    directory : path-like
        Directory holding ``dataset.toml`` (or the path of the ``dataset.toml`` itself).
    known_inputs, known_outputs : iterable of str, keyword-only
        The system's connectors; channels and time-series columns naming others are refused.
    expected_units : Mapping[str, str], keyword-only
        Units the system declares, keyed by connector name (time series, unbalance) or by
        ``"output/input"`` (FRF); a channel declaring other units is refused.
    min_points : int, keyword-only
        Fewest data rows a file may have.

    Returns
    -------
    Dataset

    Raises
    ------
    DatasetError
        Naming the file, line and column (or field) at fault.

    Warns
    -----
    IncompleteDatasetWarning
        The dataset is marked ``complete = false``.
    """
    directory = Path(directory)
    toml_path = directory if directory.name == "dataset.toml" else directory / "dataset.toml"
    directory = toml_path.parent
    try:
        text = toml_path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DatasetError(f"{toml_path}: cannot read dataset description ({exc.strerror})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DatasetError(f"{toml_path}: invalid TOML: {exc}") from None
    t = _Toml(toml_path, text)
    exp = doc.get("experiment")
    if not isinstance(exp, dict):
        raise t.fail(None, "experiment", "missing [experiment] table")

    def exp_field(key, types, default, required=False):
        if key not in exp:
            if required:
                raise t.fail(None, f"experiment.{key}", "missing (required)")
            return default
        value = exp[key]
        if not isinstance(value, types) or isinstance(value, bool) and bool not in types:
            raise t.fail(_experiment_line(text, key), f"experiment.{key}", f"wrong type: {value!r}")
        return value

    kind = exp_field("kind", (str,), None, required=True)
    if kind not in DATASET_KINDS:
        raise t.fail(
            _experiment_line(text, "kind"),
            "experiment.kind",
            f"must be one of {', '.join(DATASET_KINDS)}; got {kind!r}",
        )
    speed = exp_field("speed_rpm", (int, float), 0.0)
    if not math.isfinite(speed) or speed < 0:
        raise t.fail(
            _experiment_line(text, "speed_rpm"), "experiment.speed_rpm", f"must be >= 0, got {speed}"
        )
    complete = exp_field("complete", (bool,), True)
    reason = exp_field("reason", (str,), "")
    # What the data can resolve (calibration's noise floor): the number of averages behind each FRF line
    # (with the coherence it gives the variance of an H1 estimate) and/or a declared relative noise level.
    averages = exp_field("averages", (int,), None)
    if averages is not None and averages < 1:
        raise t.fail(_experiment_line(text, "averages"), "experiment.averages", f"must be >= 1, got {averages}")
    noise_relative = exp_field("noise_relative", (int, float), None)
    if noise_relative is not None and not (math.isfinite(noise_relative) and 0 < noise_relative < 1):
        raise t.fail(_experiment_line(text, "noise_relative"), "experiment.noise_relative",
                     f"must be a relative level in (0, 1), got {noise_relative}")
    known = {"kind", "system", "speed_rpm", "description", "complete", "reason", "averages", "noise_relative"}
    extra = {k: v for k, v in exp.items() if k not in known}

    raw = doc.get("channels")
    if not isinstance(raw, list) or not raw or not all(isinstance(c, dict) for c in raw):
        if not complete:
            # The partial dataset of a failed experiment: its recorded reason is the useful message.
            raise t.fail(_experiment_line(text, "complete"), "experiment.complete",
                         f"false and no channel was recorded: {reason or 'no reason given'}")
        raise t.fail(None, "channels", "needs at least one [[channels]] table")
    reader = {
        "frf": _read_frf_channel,
        "timeseries": _read_timeseries_channel,
        "unbalance_response": _read_unbalance_channel,
    }[kind]
    ctx = _Context(t, directory, known_inputs, known_outputs, expected_units or {}, min_points)
    channels = tuple(reader(ctx, i, c) for i, c in enumerate(raw))
    if kind == "frf":
        seen = {}
        for i, c in enumerate(channels):
            key = (c.output, c.input)
            if key in seen:
                raise t.fail(
                    _channel_line(text, i, None),
                    f"channels[{i}]",
                    f"pair {c.output!r} / {c.input!r} already given by channels[{seen[key]}]",
                )
            seen[key] = i
    if not complete:
        warnings.warn(
            f"{toml_path}: dataset is incomplete: {reason or 'no reason given'}",
            IncompleteDatasetWarning,
            stacklevel=2,
        )
    return Dataset(
        kind=kind,
        channels=channels,
        system=exp_field("system", (str,), ""),
        speed_rpm=float(speed),
        description=exp_field("description", (str,), ""),
        complete=complete,
        reason=reason,
        path=str(directory),
        extra=extra,
        averages=averages,
        noise_relative=None if noise_relative is None else float(noise_relative),
    )


@dataclass
class _Context:
    toml: _Toml
    directory: Path
    known_inputs: object
    known_outputs: object
    expected_units: Mapping
    min_points: int

    def fail(self, i: int, key: str | None, message: str) -> DatasetError:
        field_name = f"channels[{i}].{key}" if key else f"channels[{i}]"
        return self.toml.fail(_channel_line(self.toml.text, i, key), field_name, message)

    def string(self, i, c, key, *, required=True) -> str:
        if key not in c:
            if required:
                raise self.fail(i, None, f"missing field {key!r}")
            return ""
        if not isinstance(c[key], str) or (required and not c[key]):
            raise self.fail(i, key, f"must be a non-empty string, got {c[key]!r}")
        return c[key]

    def connector(self, i, c, key, *, required=True) -> str:
        name = self.string(i, c, key, required=required)
        known = self.known_inputs if key == "input" else self.known_outputs
        if name and known is not None and name not in set(known):
            raise self.fail(i, key, f"unknown {key} connector {name!r} (known: {', '.join(known)})")
        return name

    def units(self, i, c, key_for_expected: str, fixed: str | None = None) -> str:
        if "units" not in c:
            raise self.fail(i, None, "missing field 'units'")
        units = c["units"]
        if not isinstance(units, str):
            raise self.fail(i, "units", f"must be a string, got {units!r}")
        if fixed is not None and units != fixed:
            raise self.fail(
                i,
                "units",
                f"unit mismatch: the file's columns are in {fixed!r}, the channel declares {units!r}",
            )
        want = self.expected_units.get(key_for_expected)
        if want is not None and units != want:
            raise self.fail(
                i,
                "units",
                f"unit mismatch: {key_for_expected!r} is in {want!r}, the channel declares {units!r}",
            )
        return units

    def csv(self, i, c) -> tuple[Path, list[str], np.ndarray, list[int], int]:
        name = self.string(i, c, "file")
        path = self.directory / name
        # A dataset is a folder: a reference that leaves it (.., an absolute path, a link out) is refused
        # before anything is read, and the name is not echoed (it may be crafted to probe the machine).
        root = self.directory.resolve()
        if root not in path.resolve().parents:
            raise self.fail(i, "file", "must name a file inside the dataset folder")
        if not path.is_file():
            raise self.fail(i, "file", f"file {name!r} not found in {self.directory}")
        header, data, lines, header_line = _parse_csv(path)
        if data.shape[0] < self.min_points:
            raise DatasetError(f"{path}: only {data.shape[0]} data rows, at least {self.min_points} needed")
        return path, header, data, lines, header_line


def _parse_csv(path: Path) -> tuple[list[str], np.ndarray, list[int], int]:
    """Header, float data (rows, cols), the 1-based line of every data row, and of the header."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: cannot read ({exc})") from None
    header, rows, lines = None, [], []
    for n, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        fields = [f.strip() for f in s.split(",")]
        if header is None:
            header, header_line = fields, n
            for k, name in enumerate(fields, start=1):
                if not name:
                    raise DatasetError(f"{path}:{n}: column {k}: empty column name")
                if fields.index(name) != k - 1:
                    raise DatasetError(f"{path}:{n}: column {k} ({name}): duplicate column name")
            continue
        if len(fields) != len(header):
            raise DatasetError(
                f"{path}:{n}: {len(fields)} values, the header (line {header_line}) has {len(header)} columns"
            )
        row = []
        for k, (name, v) in enumerate(zip(header, fields, strict=True), start=1):
            try:
                x = float(v)
            except ValueError:
                raise DatasetError(f"{path}:{n}: column {k} ({name}): not a number: {v!r}") from None
            if not math.isfinite(x):
                raise DatasetError(f"{path}:{n}: column {k} ({name}): {v} is not a finite number")
            row.append(x)
        rows.append(row)
        lines.append(n)
    if header is None:
        raise DatasetError(f"{path}: empty file (no header line)")
    data = np.array(rows, float).reshape(len(rows), len(header))
    return header, data, lines, header_line


def _columns(
    path: Path, hline: int, header: list[str], required: list[list[str]], optional: list[str]
) -> dict[str, int]:
    """Map column name -> index; ``required`` lists alternative column sets (first complete one wins)."""
    have = set(header)
    chosen = next((alt for alt in required if set(alt) <= have), None)
    if chosen is None:
        alt = required[0]
        missing = [c for c in alt if c not in have]
        options = " or ".join(", ".join(a) for a in required)
        raise DatasetError(
            f"{path}:{hline}: missing column {missing[0]!r} (expected {options}; found {', '.join(header)})"
        )
    allowed = set(chosen) | set(optional)
    for k, name in enumerate(header, start=1):
        if name not in allowed:
            raise DatasetError(
                f"{path}:{hline}: column {k} ({name}): unexpected column (expected "
                f"{', '.join(chosen + optional)})"
            )
    return {name: header.index(name) for name in chosen + [o for o in optional if o in have]}


def _increasing(path, header, data, lines, col: int, *, allow_zero: bool = True) -> np.ndarray:
    x = data[:, col]
    name = header[col]
    bad = np.nonzero(np.diff(x) <= 0)[0]
    if bad.size:
        r = bad[0] + 1
        raise DatasetError(
            f"{path}:{lines[r]}: column {col + 1} ({name}): not strictly increasing "
            f"({float(x[r])!r} after {float(x[r - 1])!r})"
        )
    if x[0] < 0 or (x[0] == 0 and not allow_zero):
        raise DatasetError(
            f"{path}:{lines[0]}: column {col + 1} ({name}): must be "
            f"{'>= 0' if allow_zero else '> 0'}, got {float(x[0])!r}"
        )
    return x


def _in_range(path, header, data, lines, col: int, lo: float, hi: float) -> np.ndarray:
    x = data[:, col]
    bad = np.nonzero((x < lo) | (x > hi))[0]
    if bad.size:
        r = bad[0]
        raise DatasetError(
            f"{path}:{lines[r]}: column {col + 1} ({header[col]}): {float(x[r])!r} outside [{lo:g}, {hi:g}]"
        )
    return x


def _read_frf_channel(ctx: _Context, i: int, c: dict) -> FrfChannel:
    inp = ctx.connector(i, c, "input")
    out = ctx.connector(i, c, "output")
    units = ctx.units(i, c, f"{out}/{inp}")
    path, header, data, lines, hline = ctx.csv(i, c)
    cols = _columns(
        path,
        hline,
        header,
        [["frequency_hz", "magnitude_db", "phase_deg"], ["frequency_hz", "real", "imag"]],
        ["coherence"],
    )
    f = _increasing(path, header, data, lines, cols["frequency_hz"])
    if "magnitude_db" in cols:
        # exp(j phase) is the same for wrapped and unwrapped phase: both are accepted as they are.
        H = 10 ** (data[:, cols["magnitude_db"]] / 20) * np.exp(1j * np.radians(data[:, cols["phase_deg"]]))
    else:
        H = data[:, cols["real"]] + 1j * data[:, cols["imag"]]
    coh = (
        _in_range(path, header, data, lines, cols["coherence"], 0.0, 1.0)
        if "coherence" in cols
        else np.full(f.size, np.nan)
    )
    return FrfChannel(inp, out, c["file"], units, _frozen(f), _frozen(H, complex), _frozen(coh))


def _read_unbalance_channel(ctx: _Context, i: int, c: dict) -> UnbalanceChannel:
    out = ctx.connector(i, c, "output")
    inp = ctx.connector(i, c, "input", required=False)
    units = ctx.units(i, c, out, fixed="m")
    path, header, data, lines, hline = ctx.csv(i, c)
    cols = _columns(path, hline, header, [["speed_hz", "amplitude_m", "phase_deg"]], [])
    speed = _increasing(path, header, data, lines, cols["speed_hz"])
    amp = _in_range(path, header, data, lines, cols["amplitude_m"], 0.0, np.inf)
    return UnbalanceChannel(
        out, c["file"], units, _frozen(speed), _frozen(amp), _frozen(data[:, cols["phase_deg"]]), inp
    )


def _read_timeseries_channel(ctx: _Context, i: int, c: dict) -> TimeseriesChannel:
    inp = ctx.connector(i, c, "input", required=False)
    out = ctx.connector(i, c, "output", required=False)
    path, header, data, lines, hline = ctx.csv(i, c)
    if header[0] != "time_s":
        raise DatasetError(f"{path}:{hline}: column 1 ({header[0]}): the first column must be 'time_s'")
    if len(header) < 2:
        raise DatasetError(f"{path}:{hline}: no connector column after 'time_s'")
    t = _increasing(path, header, data, lines, 0)
    known = None
    if ctx.known_inputs is not None or ctx.known_outputs is not None:
        known = set(ctx.known_inputs or ()) | set(ctx.known_outputs or ())
    for k, name in enumerate(header[1:], start=2):
        if known is not None and name not in known:
            raise DatasetError(
                f"{path}:{hline}: column {k} ({name}): unknown connector (known: {', '.join(sorted(known))})"
            )
    for key, name in (("input", inp), ("output", out)):
        if name and name not in header:
            raise ctx.fail(i, key, f"connector {name!r} has no column in {c['file']}")
    if "units" not in c:
        raise ctx.fail(i, None, "missing field 'units'")
    raw_units = c["units"]
    if isinstance(raw_units, str):
        units = {name: raw_units for name in header[1:]}
    elif isinstance(raw_units, dict) and all(isinstance(v, str) for v in raw_units.values()):
        for name in raw_units:
            if name not in header:
                raise ctx.fail(i, "units", f"units given for {name!r}, which has no column in {c['file']}")
        units = {name: raw_units.get(name, "") for name in header[1:]}
    else:
        raise ctx.fail(i, "units", 'must be a string or a table {connector = "unit"}')
    for name, unit in units.items():
        want = ctx.expected_units.get(name)
        if want is not None and unit != want:
            raise ctx.fail(
                i, "units", f"unit mismatch: {name!r} is in {want!r}, the channel declares {unit!r}"
            )
    columns = {name: _frozen(data[:, k]) for k, name in enumerate(header) if k > 0}
    return TimeseriesChannel(c["file"], units, _frozen(t), columns, inp, out)
