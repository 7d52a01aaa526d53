"""Strict command-line arguments: numbers and paths checked where they are read.

Each ``*_float`` / ``*_int`` function is an argparse ``type=``: a bad value becomes argparse's one-line
``argument --step: must be a positive finite number, not '0'`` and exit status 2, before anything runs.
``float("1e400")`` is inf and ``float("nan")`` is accepted by Python: both are refused here.
:func:`output_file` and :func:`plot_file` check output paths before a run, not after it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from fmus.errors import RotorcosimError

__all__ = [
    "finite_float",
    "positive_float",
    "nonnegative_float",
    "positive_int",
    "nonnegative_int",
    "int_at_least",
    "output_file",
    "plot_file",
]


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, not {text!r}")
    return value


def finite_float(text: str) -> float:
    """A finite float (nan, inf and overflowing literals such as 1e400 are refused)."""
    return _float(text)


def positive_float(text: str) -> float:
    """A finite float > 0."""
    value = _float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive finite number, not {text!r}")
    return value


def nonnegative_float(text: str) -> float:
    """A finite float >= 0."""
    value = _float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, not {text!r}")
    return value


def int_at_least(minimum: int):
    """argparse type: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, not {text!r}")
        return value

    parse.__name__ = f"int_at_least_{minimum}"
    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def output_file(path, option: str) -> Path:
    """Check that ``path`` can be written as a file: not a directory, and its folder is not a file.

    Raises
    ------
    RotorcosimError
        Naming ``option``.
    """
    path = Path(path)
    if path.is_dir():
        raise RotorcosimError(f"{option} {path}: is a directory; give a file name")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if parent.exists() and not parent.is_dir():
        raise RotorcosimError(f"{option} {path}: {parent} is a file, not a directory")
    return path


def plot_file(path, option: str = "--plot") -> Path:
    """:func:`output_file` plus an extension matplotlib can write (checked before the run)."""
    path = output_file(path, option)
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    ext = path.suffix.lower().lstrip(".")
    if ext not in formats:
        raise RotorcosimError(
            f"{option} {path}: matplotlib cannot write {('.' + ext) if ext else 'files without an extension'}"
            f" (use one of {', '.join('.' + f for f in sorted(formats))})"
        )
    return path
