"""Exception hierarchy shared by the physics models and the orchestrator.

Every error a user can cause by bad input derives from :class:`RotorcosimError`; the CLI turns it into one
line on stderr and a non-zero exit code.
"""

from __future__ import annotations


class RotorcosimError(Exception):
    """Base class of every error caused by bad input or a failed run."""

    exit_code = 2


class DefinitionError(RotorcosimError, ValueError):
    """A model definition file (rotor, material, experiment, ...) is invalid.

    Parameters
    ----------
    file : str or path-like or None
        The file that holds the bad value.
    field : str or None
        Dotted path of the offending field, e.g. ``elements[3].length``.
    message : str
        What is wrong, in one line.
    """

    def __init__(self, file, field, message: str):
        self.file = None if file is None else str(file)
        self.field = field
        self.message = message
        where = ": ".join(p for p in (self.file, self.field) if p)
        super().__init__(f"{where}: {message}" if where else message)
