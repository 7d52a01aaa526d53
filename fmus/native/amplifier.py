"""Native (C) amplifier-actuator FMU: four axes of ``fmus/amplifier`` executed by ``c/amplifier.c``.

Same variables as the pythonfmu amplifier (``fmus/amplifier/slave.py``, taken from an instance of it):
every :class:`~fmus.amplifier.parameters.AmplifierParameters` field is an FMI parameter with the same
name, unit and start value, so ``.ssv`` files written for the Python FMU address this one unchanged. The
C code reproduces the current loop (exact exponential, or RK4 sub-steps of at most ``0.05 / omega_a``
when the supply voltage limits the slew, with the same branch test), the current limits, both force
laws and the mean force over the step ``axis_k.F_mean`` (closed-form averages of ``i`` and ``i^2`` on the
exponential, two extra RK4 states on the sub-steps), in the operation order of the Python code; it needs
no resource arrays besides the variable tables.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from fmus.amplifier.slave import N_AXES, AmplifierActuatorFmu
from fmus.build import _identifier
from fmus.native.package import package_native_fmu

KIND = "amplifier"


def build_native_amplifier(out_dir, *, name: str | None = None, platforms=None) -> Path:
    """Build the native amplifier FMU into ``out_dir``; return the ``.fmu`` path.

    Parameters
    ----------
    out_dir : path-like
        Destination folder.
    name : str, optional
        modelName / file stem (default ``amplifier``, the key of the amplifier's linear provider).
    platforms : tuple of str, optional
        FMI platforms to compile for (default all: linux64, win64, darwin64).
    """
    name = _identifier(name or "amplifier")
    with tempfile.TemporaryDirectory(prefix="rotorcosim_native_") as tmp:
        slave = AmplifierActuatorFmu(instance_name="build", resources=tmp)
        kw = {} if platforms is None else {"platforms": tuple(platforms)}
        return package_native_fmu(KIND, out_dir, slave=slave, name=name,
                                  arrays={"n_axes": np.array([N_AXES], dtype=np.int64)}, **kw)
