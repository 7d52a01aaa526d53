"""Co-simulation results: a frozen record of time series plus an incremental CSV writer.

CSV layout (docs/data-formats.md, time series): header ``time_s,<name>,...``, one row per communication point,
values written with ``repr`` precision (17 significant digits) so a CSV round trip is exact.

Durability: a run's CSV only ever holds whole rows of finished communication points (rows are appended in
blocks and flushed to the operating system), and a side-car file ``<result>.json`` (e.g. ``run.csv.json``)
says whether the rows are the whole run. It is written before the first row with ``complete: false``, so a
run killed at any moment (even by SIGKILL) leaves a CSV that parses and a marker that says it is partial;
it is rewritten atomically (write + rename) when the run ends, with the reason if incomplete.
"""

from __future__ import annotations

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
    """

    time: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    step_time: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    wall_time: float = 0.0
    stopped_early: str | None = None
    result_file: Path | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        """Column of variable ``name``, shape (n_rows,)."""
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"{name!r} was not recorded (recorded: {', '.join(self.names)})") from None

    @property
    def n_steps(self) -> int:
        """Number of completed macro steps."""
        return len(self.time) - 1

    def to_csv(self, path: str | Path) -> Path:
        """Write the result as CSV (see the module docstring); return the path."""
        path = Path(path)
        with CsvWriter(path, self.names) as writer:
            writer.write(self.time, self.values)
        return path


#: Rows formatted per string in :meth:`CsvWriter.write` (bounds the text held in memory at once).
_ROWS_PER_WRITE = 16384


class CsvWriter:
    """Append rows of a time series to a CSV file as a run progresses (context manager)."""

    def __init__(self, path: str | Path, names):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "w", encoding="utf-8", newline="\n")
        self._fh.write(",".join(["time_s", *names]) + "\n")
        self._fh.flush()  # a run that dies before its first rows still leaves a CSV that parses
        self.rows = 0

    def write(self, time: np.ndarray, values: np.ndarray) -> None:
        """Append rows ``time[i], values[i, :]`` and flush them to disk."""
        if len(time):
            block = np.column_stack([time, values])
            # One printf-style format over many rows at once: the same text as np.savetxt(fmt="%.17g")
            # (exact round trip of float64) at about twice its speed; savetxt formats row by row in Python.
            row = ",".join(["%.17g"] * block.shape[1]) + "\n"
            for i in range(0, len(block), _ROWS_PER_WRITE):
                part = block[i : i + _ROWS_PER_WRITE]
                self._fh.write((row * len(part)) % tuple(part.ravel().tolist()))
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
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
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
