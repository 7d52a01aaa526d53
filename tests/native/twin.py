"""Helpers of the native-FMU tests: drive an FMU with FMPy's low-level API on a given input schedule."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


class Driven:
    """An instantiated FMU (FMPy) with name-based get/set; ``close()`` frees and removes the unpacked copy."""

    def __init__(self, fmu, instance_name="x", *, logger=None):
        self.dir = extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix="rc_native_test_"))
        self.md = read_model_description(self.dir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        kw = {"fmiCallLogger": None}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(loggingOn=False, **({"callbacks": None} if logger is None else {}))
        del kw

    def set(self, values: dict):
        by_type = {}
        for name, v in values.items():
            var = self.vars[name]
            by_type.setdefault(var.type, ([], []))
            by_type[var.type][0].append(var.valueReference)
            by_type[var.type][1].append(v)
        for t, (vrs, vals) in by_type.items():
            if t == "Real":
                self.fmu.setReal(vrs, [float(v) for v in vals])
            elif t == "Integer":
                self.fmu.setInteger(vrs, [int(v) for v in vals])
            elif t == "Boolean":
                self.fmu.setBoolean(vrs, [bool(v) for v in vals])
            else:
                self.fmu.setString(vrs, [str(v) for v in vals])

    def get(self, names):
        return np.array(self.fmu.getReal([self.vars[n].valueReference for n in names]))

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - already in error state
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def run(fmu, schedule, outputs, *, parameters=None, h=2e-4, t0=0.0):
    """Outputs (n_steps + 1, n_out) of ``fmu`` driven by ``schedule`` [list of {input: value} per step]."""
    d = Driven(fmu)
    try:
        d.fmu.setupExperiment(startTime=t0)
        d.fmu.enterInitializationMode()
        if parameters:
            d.set(parameters)
        if schedule:
            d.set(schedule[0])
        d.fmu.exitInitializationMode()
        rows = [d.get(outputs)]
        t = t0
        for k, inputs in enumerate(schedule):
            d.set(inputs)
            d.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t = t0 + (k + 1) * h
            rows.append(d.get(outputs))
        return np.array(rows)
    finally:
        d.close()


def outputs_of(fmu) -> list[str]:
    return [v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output"]


def relative_error(a, b) -> float:
    """max |a - b| / max |b| over all entries (b the reference; both (steps, channels))."""
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a - b)))


def copy_fmu(src, dst: Path) -> Path:
    shutil.copy2(src, dst)
    return dst
