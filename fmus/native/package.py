"""Package a native FMU: modelDescription.xml from the pythonfmu twin, binaries, sources/, resources/.

The variables (names, value references, units, causality, variability, start values, dependencies) are
taken from an instance of the twin slave (``fmus/<kind>/slave.py``) through the same post-processing as
``fmus/build.py``, so an ``.ssv`` file or SSD written for the pythonfmu FMU addresses the native one
unchanged. Only the ``CoSimulation`` element (no execution tool, ``SourceFiles``) and ``generationTool``
differ. The variable tables are written into ``resources/model.rcn`` (:mod:`fmus.native.resources`) for the
generic C glue.
"""

from __future__ import annotations

import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from xml.etree import ElementTree as ET

from fmus.build import complete_description
from fmus.native import compile as cc
from fmus.native.resources import FILE_NAME, encode

#: generationTool of every native FMU (docs and ``rotorcosim doctor`` tell native from pythonfmu by it).
GENERATION_TOOL = "rotorcosim native"
_CAUSALITY = {"parameter": 0, "calculatedParameter": 1, "input": 2, "output": 3, "local": 4, "independent": 5}
_VARIABILITY = {"constant": 0, "fixed": 1, "tunable": 2, "discrete": 3, "continuous": 4}
_TYPES = {"Real": "real", "Integer": "integer", "Boolean": "boolean", "String": "string"}
_DEFAULT_VARIABILITY = "continuous"
_DEFAULT_CAUSALITY = "local"


def is_native(model_description_root: ET.Element) -> bool:
    """True if a parsed modelDescription.xml is one of ours built by this module."""
    return (model_description_root.get("generationTool") or "").startswith(GENERATION_TOOL)


def twin_description(slave, name: str) -> ET.Element:
    """The twin's complete modelDescription (as ``fmus/build.py`` writes it) with modelName ``name``."""
    slave.modelName = name
    return complete_description(slave.to_xml(), slave)


def real_indices(slave) -> dict[str, int]:
    """``{name: k}``: position of each Real variable of ``slave`` among its Reals (the C side's index k
    into ``inst->r``; the order of the modelDescription, i.e. of registration)."""
    from pythonfmu import Real

    reals = [v.name for v in slave.vars.values() if isinstance(v, Real)]
    return {name: k for k, name in enumerate(reals)}


def variable_tables(root: ET.Element) -> dict[str, object]:
    """The ``vars.*`` arrays of ``model.rcn`` (see fmus/native/README.md) from a modelDescription."""
    tables = {t: {"vr": [], "causality": [], "variability": [], "names": [], "start": []} for t in _TYPES.values()}
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        elem = next(iter(sv))
        t = _TYPES.get(elem.tag)
        if t is None:
            raise ValueError(f"variable {sv.get('name')!r}: type {elem.tag} is not supported natively")
        tab = tables[t]
        tab["vr"].append(int(sv.get("valueReference")))
        tab["causality"].append(_CAUSALITY[sv.get("causality", _DEFAULT_CAUSALITY)])
        tab["variability"].append(_VARIABILITY[sv.get("variability", _DEFAULT_VARIABILITY)])
        tab["names"].append(sv.get("name"))
        start = elem.get("start")
        if t == "real":
            tab["start"].append(float(start) if start is not None else 0.0)
        elif t == "integer":
            tab["start"].append(int(start) if start is not None else 0)
        elif t == "boolean":
            tab["start"].append(1 if start in ("true", "1") else 0)
        else:
            tab["start"].append(start or "")
    out: dict[str, object] = {}
    for t, tab in tables.items():
        for key in ("vr", "causality", "variability"):
            out[f"vars.{t}.{key}"] = [int(v) for v in tab[key]]
        out[f"vars.{t}.names"] = "\0".join(tab["names"])
        out[f"vars.{t}.start"] = "\0".join(tab["start"]) if t == "string" else tab["start"]
        if t == "real":
            out[f"vars.{t}.start"] = [float(v) for v in tab["start"]]
    import numpy as np

    for key, value in list(out.items()):
        if isinstance(value, list):
            out[key] = np.asarray(value, dtype=float if key == "vars.real.start" else np.int64)
    return out


def _native_cosimulation(root: ET.Element, name: str, files: Iterable[str]) -> None:
    root.set("generationTool", GENERATION_TOOL)
    old = root.find("CoSimulation")
    pos = list(root).index(old)
    root.remove(old)
    cs = ET.Element("CoSimulation", {
        "modelIdentifier": name,
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false",
        "providesDirectionalDerivative": "false",
    })
    sf = ET.SubElement(cs, "SourceFiles")
    for f in files:
        if f.endswith(".c"):
            ET.SubElement(sf, "File", name=f)
    root.insert(pos, cs)


def package_native_fmu(kind: str, out_dir, *, slave, name: str, arrays: Mapping[str, object],
                       extra_resources: Iterable = (), description: str | None = None,
                       platforms=tuple(cc.PLATFORMS)) -> Path:
    """Write ``out_dir/<name>.fmu``: the native FMU of ``kind`` with the twin ``slave``'s variables.

    Parameters
    ----------
    kind : str
        Native model kind: C source ``fmus/native/c/<kind>.c``.
    out_dir : path-like
        Destination folder (created).
    slave : pythonfmu.Fmi2Slave
        An instance of the twin slave, constructed as ``fmus/build.py`` does (its resources present).
    name : str
        modelName, modelIdentifier and file stem (the twin's name, so linear providers key on it).
    arrays : mapping
        The kind's own arrays for ``resources/model.rcn`` ({name: ndarray | str}).
    extra_resources : iterable of path-like
        Files copied into ``resources/`` (e.g. the rotor's ``rotor_model.npz``).
    description : str, optional
        Replaces the twin's description attribute.
    platforms : tuple of str
        FMI platforms to compile for (default: linux64, win64, darwin64).
    """
    root = twin_description(slave, name)
    if description:
        root.set("description", description)
    src = cc.source_files(kind)
    _native_cosimulation(root, name, [p.name for p in src])
    ET.indent(root)
    clash = {k for k in arrays if k.startswith("vars.") or k in ("guid", "kind")}
    if clash:
        raise ValueError(f"native kind {kind!r}: reserved resource array name(s) {sorted(clash)}")
    rcn = {"guid": root.get("guid"), "kind": kind, **variable_tables(root), **arrays}
    binaries = cc.compile_kind(kind, platforms)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / f"{name}.fmu"
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", ET.tostring(root, encoding="UTF-8", xml_declaration=True))
        for platform, data in binaries.items():
            info = zipfile.ZipInfo(f"binaries/{platform}/{name}{cc.PLATFORMS[platform][1]}")
            info.external_attr = 0o755 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)
        for p in src:
            z.write(p, f"sources/{p.name}")
        z.writestr(f"resources/{FILE_NAME}", encode(rcn))
        for p in extra_resources:
            z.write(p, f"resources/{Path(p).name}")
    tmp.replace(fmu)
    return fmu
