"""Co-simulation results: a frozen record of time series plus an incremental CSV writer.

CSV layout (docs/data-formats.md, time series): header ``time_s,<name>,...``, one row per communication point,
values written with ``repr`` precision (17 significant digits) so a CSV round trip is exact. Recorded String
variables follow the Real columns as text columns, every value quoted (:mod:`csv` quoting: ``"`` doubled;
commas and line breaks kept inside the quotes); :func:`read_csv` returns them in ``CoSimResult.strings``.

Durability: a run's CSV only ever holds whole rows of finished communication points (rows are appended in
blocks and flushed to the operating system), and a side-car file ``<result>.json`` (e.g. ``run.csv.json``)
says whether the rows are the whole run. It is written before the first row with ``complete: false``, so a
run killed at any moment (even by SIGKILL) leaves a CSV that parses and a marker that says it is partial;
it is rewritten atomically (write + rename) when the run ends, with the reason if incomplete.
"""

from __future__ import annotations

import csv
import io
import json
import os
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

__all__ = ["CoSimResult", "CsvWriter", "read_csv", "status_path", "write_status", "read_status"]


@dataclass(frozen=True)
class CoSimResult:
    """Result of one co-simulation run.

    Attributes
    ----------
    time : ndarray, shape (n_rows,)
        Communication points [s], ``t0 + n * h``.
    names : tuple of str
        Recorded variables (``"component.variable"`` or system connector names).
    values : ndarray, shape (n_rows, n_vars)
        Recorded values in the FMU/SSD units of each variable.
    step_time : mapping
        Wall time spent in ``fmi2DoStep`` per component [s].
    wall_time : float
        Wall time of the stepping loop [s].
    stopped_early : str or None
        Why the run ended before the stop time (fmi2Discard), else None.
    result_file : Path or None
        CSV written during the run, if any.
    strings : mapping
        Recorded String variables: ``{name: tuple of str, one per row}`` (not part of ``names``/``values``).
    """

    time: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    step_time: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    wall_time: float = 0.0
    stopped_early: str | None = None
    result_file: Path | None = None
    strings: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))

    def __getitem__(self, name: str):
        """Column of variable ``name``: ndarray shape (n_rows,), or a tuple of str for a String variable."""
        if name in self.strings:
            return self.strings[name]
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            recorded = ", ".join([*self.names, *self.strings])
            raise KeyError(f"{name!r} was not recorded (recorded: {recorded})") from None

    @property
    def n_steps(self) -> int:
        """Number of completed macro steps."""
        return len(self.time) - 1

    def to_csv(self, path: str | Path) -> Path:
        """Write the result as CSV (see the module docstring); return the path."""
        path = Path(path)
        strings = list(zip(*self.strings.values(), strict=True)) if self.strings else None
        with CsvWriter(path, self.names, string_names=tuple(self.strings)) as writer:
            writer.write(self.time, self.values, strings)
        return path


#: Rows formatted per string in :meth:`CsvWriter.write` (bounds the text held in memory at once).
_ROWS_PER_WRITE = 16384


class CsvWriter:
    """Append rows of a time series to a CSV file as a run progresses (context manager)."""

    def __init__(self, path: str | Path, names, *, string_names=()):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "w", encoding="utf-8", newline="\n")
        self._fh.write(",".join(["time_s", *names, *string_names]) + "\n")
        self._n_strings = len(string_names)
        self._fh.flush()  # a run that dies before its first rows still leaves a CSV that parses
        self.rows = 0

    def write(self, time: np.ndarray, values: np.ndarray, strings=None) -> None:
        """Append rows ``time[i], values[i, :], strings[i]`` and flush them to disk.

        ``strings``: one sequence of str per row (the String columns), when the writer has String names.
        """
        if len(time) and self._n_strings:
            self._write_with_strings(time, values, strings)
        elif len(time):
            block = np.column_stack([time, values])
            # One printf-style format over many rows at once: the same text as np.savetxt(fmt="%.17g")
            # (exact round trip of float64) at about twice its speed; savetxt formats row by row in Python.
            row = ",".join(["%.17g"] * block.shape[1]) + "\n"
            for i in range(0, len(block), _ROWS_PER_WRITE):
                part = block[i : i + _ROWS_PER_WRITE]
                self._fh.write((row * len(part)) % tuple(part.ravel().tolist()))
            self._fh.flush()
            self.rows += len(time)

    def _write_with_strings(self, time, values, strings) -> None:
        if strings is None or len(strings) != len(time):
            raise ValueError(f"{self.path}: {len(time)} rows need as many rows of String values")
        buf = io.StringIO()
        # QUOTE_NONNUMERIC quotes exactly the str fields, which read_csv reads back as text; repr of a float
        # (what csv writes) round-trips exactly, like %.17g.
        out = csv.writer(buf, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n")
        for t, row, srow in zip(np.asarray(time).tolist(), np.asarray(values).tolist(), strings, strict=True):
            out.writerow([t, *row, *srow])
        self._fh.write(buf.getvalue())
        self._fh.flush()
        self.rows += len(time)

    def close(self) -> None:
        """Close the file."""
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_csv(path: str | Path) -> CoSimResult:
    """Read a CSV written by :class:`CsvWriter` back into a :class:`CoSimResult`."""
    path = Path(path)
    with open(path, encoding="utf-8", newline="") as fh:
        header = fh.readline().strip().split(",")
        first = fh.readline()
        if '"' in first:  # String columns: quoted text (see the module docstring)
            fh.seek(0)
            fh.readline()
            rows = list(csv.reader(fh, quoting=csv.QUOTE_NONNUMERIC))
            is_text = [isinstance(v, str) for v in rows[0]]
            real = [j for j, text in enumerate(is_text) if not text]
            text = [j for j, text in enumerate(is_text) if text]
            data = np.array([[row[j] for j in real] for row in rows], dtype=float).reshape(len(rows), len(real))
            strings = {header[j]: tuple(row[j] for row in rows) for j in text}
            return CoSimResult(time=data[:, 0], names=tuple(header[j] for j in real[1:]), values=data[:, 1:],
                               result_file=path, strings=MappingProxyType(strings))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return CoSimResult(time=data[:, 0], names=tuple(header[1:]), values=data[:, 1:], result_file=path)


def status_path(result_file: str | Path) -> Path:
    """The side-car status file of a result file: ``run.csv`` -> ``run.csv.json``."""
    result_file = Path(result_file)
    return result_file.with_name(result_file.name + ".json")


def write_status(result_file: str | Path, **fields) -> Path:
    """Write the side-car status of ``result_file`` atomically; return its path.

    Parameters
    ----------
    result_file : path-like
        The CSV the status describes.
    **fields
        JSON-serializable entries; conventionally ``complete`` (bool), ``reason`` (str or None),
        ``rows`` (int), ``last_time_s`` and ``stop_time_s`` [s].
    """
    path = status_path(result_file)
    record = {"result_file": Path(result_file).name, **fields, "written_unix_s": round(_time.time(), 3)}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path


def read_status(result_file: str | Path) -> dict:
    """The side-car status of ``result_file`` as a dict (see :func:`write_status`)."""
    return json.loads(status_path(result_file).read_text(encoding="utf-8"))
