"""Fixtures for the orchestrator tests: small pythonfmu FMUs built once per session, and SSD writers.

pythonfmu 0.7 writes neither units nor ``dependencies`` into modelDescription.xml, so :func:`_build` adds
them from each source's ``UNITS`` and ``DEPENDENCIES`` class attributes (the answers the tests check depend
on the feedthrough being declared exactly).
"""

from __future__ import annotations

import importlib.util
import zipfile
from pathlib import Path

import pytest
from lxml import etree

SOURCES = Path(__file__).parent / "fmu_sources"
NAMES = ("Ramp", "Gain", "Accumulator", "Failing", "NanSource", "MassSpring", "Spring")


def _model_class(script: Path):
    spec = importlib.util.spec_from_file_location(f"_rotorcosim_test_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return getattr(module, script.stem)


def _patch_description(xml: bytes, units: dict, dependencies: dict) -> bytes:
    root = etree.fromstring(xml)
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {v.get("name"): i + 1 for i, v in enumerate(variables)}
    for v in variables:
        if v.get("name") in units:
            v[0].set("unit", units[v.get("name")])
    outputs = root.find("ModelStructure/Outputs")
    for unknown in outputs if outputs is not None else ():
        name = variables[int(unknown.get("index")) - 1].get("name")
        if name in dependencies:
            deps = dependencies[name]
            unknown.set("dependencies", " ".join(str(index[d]) for d in deps))
            if deps:
                unknown.set("dependenciesKind", " ".join("dependent" for _ in deps))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8")


def _build(name: str, out: Path) -> Path:
    from pythonfmu import FmuBuilder

    script = SOURCES / f"{name}.py"
    built = Path(FmuBuilder.build_FMU(script, dest=out / "raw"))
    cls = _model_class(script)
    target = out / f"{name}.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = _patch_description(data, getattr(cls, "UNITS", {}), getattr(cls, "DEPENDENCIES", {}))
            dst.writestr(info, data)
    return target


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """``{model name: path of the built .fmu}`` for every test FMU source."""
    out = tmp_path_factory.mktemp("fmus")
    return {name: _build(name, out) for name in NAMES}
