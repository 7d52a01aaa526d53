"""SIGINT and SIGTERM during a run: end it cleanly instead of dying with a half-written result.

:func:`interruptible` installs handlers (main thread only; elsewhere it does nothing) that record the
signal and raise :class:`RunInterrupted` at the next Python instruction, unless the run is inside a
critical section (``guard.critical``: writing result rows), in which case the run checks
``guard.signum`` itself when the section ends. The exit code of the CLI is the shell's convention,
128 + signal number: 130 for SIGINT (Ctrl-C), 143 for SIGTERM (``timeout``, batch schedulers).

An FMU that hangs inside native code does not return to Python, so no Python handler can run: use
``rotorcosim run --isolate``, whose watching process handles the signal (:mod:`orchestrator.isolation`).
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

from fmus.errors import RotorcosimError

__all__ = ["RunInterrupted", "Guard", "interruptible", "SIGNALS"]

#: Signals that end a run cleanly.
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class RunInterrupted(RotorcosimError):
    """The run was ended by a signal; ``exit_code`` is 128 + the signal number."""

    def __init__(self, signum: int, message: str | None = None):
        self.signum = int(signum)
        self.exit_code = 128 + self.signum
        super().__init__(message or f"interrupted by {signal.Signals(self.signum).name}")


class Guard:
    """Signal state of one run: ``signum`` once a signal arrived, ``critical`` while rows are written."""

    __slots__ = ("signum", "critical")

    def __init__(self):
        self.signum: int | None = None
        self.critical = False

    def check(self) -> None:
        """Raise :class:`RunInterrupted` if a signal arrived."""
        if self.signum is not None:
            raise RunInterrupted(self.signum)


@contextmanager
def interruptible(enabled: bool = True):
    """Context manager yielding a :class:`Guard`; SIGINT/SIGTERM raise :class:`RunInterrupted` inside.

    Parameters
    ----------
    enabled : bool
        False: yield a guard and install nothing (library use, where the caller owns the signals).
    """
    guard = Guard()
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield guard
        return

    def handler(signum, frame):
        first = guard.signum is None
        guard.signum = signum
        if first and not guard.critical:
            raise RunInterrupted(signum)

    previous = {s: signal.signal(s, handler) for s in SIGNALS}
    try:
        yield guard
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
