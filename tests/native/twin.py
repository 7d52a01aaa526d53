"""Helpers of the native-FMU tests: drive an FMU with FMPy's low-level API on a given input schedule."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


class Driven:
    """An instantiated FMU (FMPy) with name-based get/set; ``close()`` frees and removes the unpacked copy."""

    def __init__(self, fmu, instance_name="x", *, logger=None):
        self.dir = extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix="rc_native_test_"))
        self.md = read_model_description(self.dir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(loggingOn=False, **({"callbacks": None} if logger is None else {}))

    def initialize(self, values: dict, *, start_time: float = 0.0) -> None:
        """setupExperiment, set ``values`` in initialization mode, exitInitializationMode."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(values)
        self.fmu.exitInitializationMode()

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


def exit_init_log(fmu, values: dict, capfd, instance_name: str) -> str:
    """What the FMU logs (captured stdout) when ``values`` make fmi2ExitInitializationMode fail."""
    d = Driven(fmu, instance_name)
    try:
        d.fmu.setupExperiment(startTime=0.0)
        d.fmu.enterInitializationMode()
        d.set(values)
        with pytest.raises(Exception):  # noqa: B017 - FMPy raises a plain Exception on fmi2Error
            d.fmu.exitInitializationMode()
    finally:
        d.close()
    return capfd.readouterr().out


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


def host_args(host, fmu, folder: Path, *, input_name: str, outputs, n_steps: int, h: float,
              nonlinear: bool = False, lib=None) -> list[str]:
    """Command line of fmus/native/c/host.c for ``fmu`` unpacked into ``folder``, under ``env -i``.

    ``nonlinear`` skips the host's doubled-input linearity check (``-n``); ``lib`` replaces the binary.
    """
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = lib or folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return ["env", "-i", str(host), *(["-n"] if nonlinear else []), str(lib), (folder / "resources").as_uri(),
            md.guid, str(n_steps), repr(h), str(vr[input_name]), *(str(vr[name]) for name in outputs)]


def host_run(args) -> list[float]:
    """Run the C host once; it must exit 0. Returns the outputs it printed after ``RESULT``."""
    proc = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-500:])
    return [float(v) for v in proc.stdout.split("RESULT", 1)[1].split()]


def host_runs_agree(args, runs: int = 20) -> list[float]:
    """Run the C host ``runs`` times: every run exits 0 and prints the same outputs; returns them."""
    results = [host_run(args) for _ in range(runs)]
    assert all(r == results[0] for r in results)
    return results[0]
