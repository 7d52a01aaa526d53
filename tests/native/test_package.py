"""What a native FMU archive holds: a valid FMI 2.0 description equal to the twin's, three platforms, sources."""

from __future__ import annotations

import struct
import zipfile
from xml.etree import ElementTree as ET

import pefile
import pytest
from fmpy.validation import validate_fmu
from macholib.mach_o import CPU_TYPE_NAMES
from macholib.MachO import MachO

from fmus.native.resources import encode, read_rcn

FMI2_CS = {"fmi2Instantiate", "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
           "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2SetReal",
           "fmi2GetInteger", "fmi2SetInteger", "fmi2GetBoolean", "fmi2SetBoolean", "fmi2GetString",
           "fmi2SetString", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus",
           "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus", "fmi2GetTypesPlatform",
           "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
           "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
           "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"}


def _md(fmu) -> ET.Element:
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def _variables(root):
    out = []
    for sv in root.find("ModelVariables"):
        t = next(iter(sv))
        out.append((sv.get("name"), sv.get("valueReference"), sv.get("causality"), sv.get("variability"),
                    t.tag, t.get("unit"), t.get("start")))
    return out


def test_fmpy_validate_is_clean(native_rotor, native_support):
    assert validate_fmu(str(native_rotor)) == []
    assert validate_fmu(str(native_support)) == []


def test_support_description_equals_the_twins(native_support, twin_support):
    nat, py = _md(native_support), _md(twin_support)
    assert nat.get("modelName") == py.get("modelName") == "support"
    assert _variables(nat) == _variables(py)
    assert [(u.get("index"), u.get("dependencies")) for u in nat.find("ModelStructure/Outputs")] == \
        [(u.get("index"), u.get("dependencies")) for u in py.find("ModelStructure/Outputs")]


def test_description_equals_the_twins_except_the_runtime(native_rotor, twin_rotor):
    nat, py = _md(native_rotor), _md(twin_rotor)
    assert nat.get("modelName") == py.get("modelName") == "hmbtr_rotor"
    assert _variables(nat) == _variables(py)
    assert all(v[5] for v in _variables(nat) if v[4] == "Real")  # a unit on every Real
    deps = [(u.get("index"), u.get("dependencies")) for u in nat.find("ModelStructure/Outputs")]
    assert deps == [(u.get("index"), u.get("dependencies")) for u in py.find("ModelStructure/Outputs")]
    assert nat.get("generationTool") == "rotorcosim native"
    cs = nat.find("CoSimulation")
    assert cs.get("needsExecutionTool") == "false"
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"
    assert cs.get("canBeInstantiatedOnlyOncePerProcess") == "false"
    listed = {f.get("name") for f in cs.find("SourceFiles")}
    with zipfile.ZipFile(native_rotor) as z:
        names = set(z.namelist())
    assert listed == {"fmi2_glue.c", "statespace.c"}
    assert {f"sources/{n}" for n in listed} | {"sources/model.h", "sources/fmi2Functions.h"} <= names
    assert {"resources/model.rcn", "resources/rotor_model.npz"} <= names


def _binary(fmu, platform, suffix):
    with zipfile.ZipFile(fmu) as z:
        return z.read(f"binaries/{platform}/hmbtr_rotor{suffix}")


def test_win64_binary_is_a_pe32plus_dll_exporting_only_fmi2(native_rotor):
    pe = pefile.PE(data=_binary(native_rotor, "win64", ".dll"))
    assert pe.FILE_HEADER.Machine == pefile.MACHINE_TYPE["IMAGE_FILE_MACHINE_AMD64"]
    assert pe.is_dll() and pe.OPTIONAL_HEADER.Magic == 0x20B  # PE32+
    exports = {e.name.decode() for e in pe.DIRECTORY_ENTRY_EXPORT.symbols}
    assert exports == FMI2_CS
    imports = {e.dll.decode().lower() for e in pe.DIRECTORY_ENTRY_IMPORT}
    assert all(d == "kernel32.dll" or d.startswith("api-ms-win-crt-") for d in imports), imports


def test_darwin64_binary_is_universal_x86_64_arm64_exporting_fmi2(native_rotor, tmp_path):
    data = _binary(native_rotor, "darwin64", ".dylib")
    assert struct.unpack_from(">I", data)[0] == 0xCAFEBABE
    path = tmp_path / "lib.dylib"
    path.write_bytes(data)
    macho = MachO(str(path))
    assert sorted(CPU_TYPE_NAMES[h.header.cputype] for h in macho.headers) == ["ARM64", "x86_64"]
    for header in macho.headers:
        assert header.header.filetype == 6  # MH_DYLIB
        from macholib.SymbolTable import SymbolTable

        table = SymbolTable(macho, header)
        exported = {name.decode()[1:] for _, name in table.extdefsyms}  # C names carry a leading "_"
        # besides the linker's own __mh_dylib_header / __dso_handle, only the FMI functions
        assert {n for n in exported if not n.startswith("_")} == FMI2_CS


def test_linux64_binary_exports_fmi2_and_hides_the_glue(native_rotor, tmp_path):
    import ctypes

    path = tmp_path / "lib.so"
    path.write_bytes(_binary(native_rotor, "linux64", ".so"))
    lib = ctypes.CDLL(str(path))
    for name in FMI2_CS:
        getattr(lib, name)
    for internal in ("rc_log", "rc_f64", "model_do_step", "expm"):
        with pytest.raises(AttributeError):
            getattr(lib, internal)


def test_resource_container_round_trip():
    arrays = {"a": [1.0, 2.5], "n": [3, -4], "s": "x\0yz", "empty": [], "eight": "12345678"}
    import numpy as np

    arrays["a"], arrays["n"], arrays["empty"] = np.array(arrays["a"]), np.array(arrays["n"]), np.zeros(0)
    path_data = encode(arrays)
    assert len(path_data) % 8 == 0
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "m.rcn"
        p.write_bytes(path_data)
        back = read_rcn(p)
    assert back["s"] == "x\0yz" and back["eight"] == "12345678"
    assert back["a"].tolist() == [1.0, 2.5] and back["n"].tolist() == [3, -4] and back["empty"].size == 0
