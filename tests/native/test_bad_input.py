"""Bad input to a native FMU: a one-line logged reason and NULL / fmi2Error, never a crash.

Missing resources folder, truncated or corrupt resource file, an array of the wrong size, a GUID that
is not the description's, a NaN parameter, moving-base rotation (Python-only physics). Through the
project's master: tests/native/test_native_master.py.
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from fmus.native.resources import encode, read_rcn

ROOT = Path(__file__).resolve().parents[2]  # the repository (not from conftest: other folders have one)


class Host:
    """FMPy slave on an unpacked FMU folder that keeps the FMU's log messages."""

    def __init__(self, folder: Path):
        md = read_model_description(str(folder / "modelDescription.xml"))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log: list[str] = []
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=str(folder),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bad")
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: self.log.append(msg.decode()))
        self._cb = cb
        from fmpy import calloc, free
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def instantiate(self):
        self.slave.instantiate(callbacks=self._cb)


def _unpacked(fmu, tmp_path) -> Path:
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


def _instantiate_fails(folder) -> str:
    host = Host(folder)
    with pytest.raises(Exception, match="instantiate"):
        host.instantiate()
    assert len(host.log) == 1 and "\n" not in host.log[0]
    return host.log[0]


def test_missing_resources_folder(native_rotor, tmp_path):
    folder = _unpacked(native_rotor, tmp_path)
    shutil.rmtree(folder / "resources")
    assert "missing or unreadable resources folder" in _instantiate_fails(folder)


def test_truncated_resource_file(native_rotor, tmp_path):
    folder = _unpacked(native_rotor, tmp_path)
    rcn = folder / "resources" / "model.rcn"
    rcn.write_bytes(rcn.read_bytes()[: rcn.stat().st_size // 2])
    assert "truncated" in _instantiate_fails(folder)


def test_corrupt_resource_file(native_rotor, tmp_path):
    folder = _unpacked(native_rotor, tmp_path)
    rcn = folder / "resources" / "model.rcn"
    rcn.write_bytes(b"JUNK" + rcn.read_bytes()[4:])
    assert "corrupt (bad magic)" in _instantiate_fails(folder)


def test_flipped_byte_in_a_matrix(native_rotor, tmp_path):
    folder = _unpacked(native_rotor, tmp_path)
    rcn = folder / "resources" / "model.rcn"
    data = bytearray(rcn.read_bytes())
    data[len(data) // 2] ^= 0x10  # a changed number, structure intact
    rcn.write_bytes(bytes(data))
    assert "checksum mismatch" in _instantiate_fails(folder)


def test_matrix_of_the_wrong_size(native_rotor, tmp_path):
    folder = _unpacked(native_rotor, tmp_path)
    rcn = folder / "resources" / "model.rcn"
    arrays = read_rcn(rcn)
    n = int(arrays["ss.dims"][0])
    arrays["A1"] = arrays["A1"][:-1]
    rcn.write_bytes(encode(arrays))
    assert _instantiate_fails(folder) == f"resource array 'A1' has {n * n - 1} elements, expected {n * n}"


def test_resources_of_another_fmu(native_rotor, tmp_path):
    folder = _unpacked(native_rotor, tmp_path)
    rcn = folder / "resources" / "model.rcn"
    arrays = read_rcn(rcn)
    arrays["guid"] = "{00000000-0000-0000-0000-000000000000}"
    rcn.write_bytes(encode(arrays))
    assert _instantiate_fails(folder).startswith("GUID mismatch")


@pytest.mark.parametrize("name", ["modal_damping_scale", "pedestal.AMB_DE.frequency_hz", "initial.AMB_DE.x"])
def test_nan_parameter_fails_initialization_naming_it(native_rotor, tmp_path, name):
    host = Host(_unpacked(native_rotor, tmp_path))
    host.instantiate()
    host.slave.setupExperiment(startTime=0.0)
    host.slave.enterInitializationMode()
    host.slave.setReal([host.vr[name]], [float("nan")])
    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        host.slave.exitInitializationMode()
    assert host.log[-1] == f"parameter {name} = nan is not finite"
    host.slave.freeInstance()


def test_nan_support_parameter_names_it(native_support, tmp_path):
    host = Host(_unpacked(native_support, tmp_path))
    host.instantiate()
    host.slave.setupExperiment(startTime=0.0)
    host.slave.enterInitializationMode()
    host.slave.setReal([host.vr["height"]], [float("nan")])
    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        host.slave.exitInitializationMode()
    assert "parameter height = nan: must be finite" in host.log[-1]
    host.slave.freeInstance()


def test_moving_base_rotation_is_refused_with_the_python_fmu_named(native_dir, tmp_path):
    from fmus.native.rotor import build_native_rotor

    fmu = build_native_rotor(native_dir, rotor_definition=ROOT / "examples/ship_rotor/rotor.toml",
                             name="ship_rotor", platforms=("linux64",))
    host = Host(_unpacked(fmu, tmp_path))
    host.instantiate()
    host.slave.setupExperiment(startTime=0.0)
    host.slave.enterInitializationMode()
    host.slave.exitInitializationMode()
    host.slave.doStep(0.0, 1e-3)  # at rest: fine
    host.slave.setReal([host.vr["base.wx"]], [0.1])
    with pytest.raises(Exception, match="fmi2DoStep"):
        host.slave.doStep(1e-3, 1e-3)
    assert "moving-base rotation needs the Python rotor FMU (build-fmus --python)" in host.log[-1]
    assert "base.wx" in host.log[-1]
    host.slave.freeInstance()
