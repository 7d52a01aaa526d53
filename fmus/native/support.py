"""Native viscoelastic support FMU: the Prony ring damper of ``fmus/support/slave.py``, run by ``c/prony.c``.

Same variables (taken from an instance of the twin), parameters validated in C with the twin's rules, the
same exact Hermite step. Resources: the number of declared Prony terms and the gas constant of the
Arrhenius law (``fmus.support.temperature.GAS_CONSTANT``), so the physics constants stay in Python.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from fmus.build import _identifier
from fmus.native.package import package_native_fmu
from fmus.support.slave import MAX_TERMS, ViscoelasticSupportSlave
from fmus.support.temperature import GAS_CONSTANT

KIND = "prony"


def build_native_support(out_dir, *, name: str | None = None, platforms=None) -> Path:
    """Build the native support FMU into ``out_dir`` (modelName ``name``, default ``support``)."""
    name = _identifier(name or "support")
    with tempfile.TemporaryDirectory(prefix="rotorcosim_native_") as tmp:
        slave = ViscoelasticSupportSlave(instance_name="build", resources=tmp)
        arrays = {"support.n_max": np.array([MAX_TERMS], dtype=np.int64),
                  "support.gas_constant": np.array([GAS_CONSTANT])}
        kw = {} if platforms is None else {"platforms": tuple(platforms)}
        return package_native_fmu(KIND, out_dir, slave=slave, name=name, arrays=arrays, **kw)
