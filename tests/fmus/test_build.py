"""The built FMUs: valid modelDescription, truthful dependencies, units, standalone resources."""

import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy.validation import validate_fmu

from fmus.build import build_fmu, discover_slaves
from fmus.errors import DefinitionError


def _md(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml")), z.namelist()


@pytest.mark.parametrize("kind", ["amplifier", "controller", "rotor"])
def test_fmpy_validation_reports_no_problems(built_fmus, kind):
    assert validate_fmu(str(built_fmus[kind])) == []


@pytest.mark.parametrize("kind", ["amplifier", "controller", "rotor"])
def test_every_variable_has_description_and_every_real_a_declared_unit(built_fmus, kind):
    root, _ = _md(built_fmus[kind])
    declared = {u.get("name") for u in root.find("UnitDefinitions")}
    for sv in root.find("ModelVariables"):
        assert sv.get("description"), sv.get("name")
        real = sv.find("Real")
        if real is not None:
            assert real.get("unit") in declared, sv.get("name")


def _dependencies(root):
    names = [sv.get("name") for sv in root.find("ModelVariables")]
    deps = {}
    for u in root.find("ModelStructure/Outputs"):
        idx = u.get("dependencies").split()
        deps[names[int(u.get("index")) - 1]] = {names[int(i) - 1] for i in idx}
    return deps


def test_direct_feedthrough_is_declared_truthfully(built_fmus):
    amp = _dependencies(_md(built_fmus["amplifier"])[0])
    assert amp["axis_2.F"] == {"axis_2.x"}  # force follows x at once, u only through the current state
    assert amp["axis_2.i_c"] == set()
    assert amp["axis_2.F_mean"] == {"axis_2.x"}  # the step-average force, x held over the step
    ctl = _dependencies(_md(built_fmus["controller"])[0])
    # Sampled-data convention: the command read after a step is the DAC signal averaged over that step, from
    # samples taken at its start; setting an input never changes it (docs/fmus.md, controller timing).
    assert ctl["ch_1.u"] == set()
    assert ctl["ch_3.v"] == {"ch_3.y"}
    rot = _dependencies(_md(built_fmus["rotor"])[0])
    assert rot == {"AMB_DE.x": set(), "AMB_NDE.x": set(), "AMB_DE.vx": set(), "AMB_NDE.vx": set()}


def test_fmus_carry_the_physics_package_and_the_rotor_definition(built_fmus):
    _, names = _md(built_fmus["rotor"])
    assert "resources/rotor_model.npz" in names
    assert "resources/fmus/amplifier/actuator.py" in names
    assert "resources/fmus/rotor/linear.py" in names
    assert not any("__pycache__" in n for n in names)


def test_discovery_finds_our_slaves():
    kinds = discover_slaves()
    assert {"amplifier", "controller", "rotor"} <= set(kinds)


def test_bad_build_requests_name_the_problem(tmp_path):
    with pytest.raises(DefinitionError, match="no slave"):
        build_fmu("warp_drive", tmp_path)
    with pytest.raises(DefinitionError, match="rotor definition"):
        build_fmu("rotor", tmp_path)
    with pytest.raises(DefinitionError, match="identifier"):
        build_fmu("amplifier", tmp_path, name="bad-name")


def test_every_fmu_parameter_and_variable_is_documented(built_fmus):
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "fmus.md").read_text()
    for kind in ("amplifier", "controller", "rotor"):
        root, _ = _md(built_fmus[kind])
        for sv in root.find("ModelVariables"):
            name = sv.get("name")
            generic = re.sub(r"^(axis|ch)_\d", r"\1_k", name)
            generic = re.sub(r"^initial\.AMB_(N?DE)\.x$", "initial.<station>.x", generic)
            generic = re.sub(r"^AMB_N?DE\.", "<station>.", generic)
            generic = re.sub(r"^(pedestal|added_mass)\.AMB_N?DE\b", r"\1.<station>", generic)
            assert f"`{generic}`" in doc, f"{kind}: {name} ({generic}) missing from docs/fmus.md"


def test_fmu_built_for_other_variables_refuses_to_instantiate(built_fmus, tmp_path):
    """An FMU whose recorded variable list differs from the running slave's fails with a rebuild hint."""
    import json
    import zipfile

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from fmus.fmi_variables import INTERFACE_FILE

    stale = tmp_path / "stale.fmu"
    with zipfile.ZipFile(built_fmus["amplifier"]) as src, zipfile.ZipFile(stale, "w") as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == f"resources/{INTERFACE_FILE}":
                data = json.dumps(json.loads(data)[:-1]).encode()  # one variable fewer than today's slave
            dst.writestr(info, data)
    md = read_model_description(str(stale))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(stale)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="stale")
    with pytest.raises(Exception, match="(?i)instantiate"):  # FMPy raises a plain Exception here
        fmu.instantiate()
