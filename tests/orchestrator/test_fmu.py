"""The FMU adapter: life cycle, several instances, status handling, defensive ModelStructure reading."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from lxml import etree
from numpy.testing import assert_array_equal

from orchestrator.errors import FmuDiscard, FmuStepError, WiringError
from orchestrator.fmu import FmuInstance, Port, read_description
from orchestrator.ssp import ParameterValue

H = 0.125


def _run(inst, desc, n, *, inputs=None):
    """Step ``inst`` n times from 0 reading 'y'; set 'u' to inputs[i] before step i."""
    y = Port("Real", [desc.variables["y"]])
    u = Port("Real", [desc.variables["u"]]) if inputs is not None else None
    out = []
    for i in range(n):
        if u is not None:
            u.values[0] = inputs[i]
            inst.write(u)
        inst.step(i * H, H)
        inst.read(y)
        out.append(y.values[0])
    return np.array(out)


def test_feedthrough_is_read_from_dependencies(fmus):
    gain = read_description(fmus["Gain"], component="g")
    acc = read_description(fmus["Accumulator"], component="a")
    assert gain.feedthrough["y"] == {"u"}
    assert acc.feedthrough["y"] == frozenset()
    assert gain.variables["u"].unit == "m" and gain.variables["u"].causality == "input"


def test_missing_dependencies_attribute_means_all_inputs(fmus, tmp_path):
    """pythonfmu writes Outputs without 'dependencies': FMI 2.0 says 'depends on all inputs'."""
    stripped = tmp_path / "Acc.fmu"
    with zipfile.ZipFile(fmus["Accumulator"]) as src, zipfile.ZipFile(stripped, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                root = etree.fromstring(data)
                for unknown in root.iter("Unknown"):
                    unknown.attrib.pop("dependencies", None)
                    unknown.attrib.pop("dependenciesKind", None)
                data = etree.tostring(root)
            dst.writestr(info, data)
    assert read_description(stripped, component="a").feedthrough["y"] == {"u"}


def test_instantiate_free_instantiate_again_gives_the_same_run(fmus):
    desc = read_description(fmus["Accumulator"], component="acc")
    inst = FmuInstance(desc, "acc", parameters={"x0": ParameterValue("x0", 1.0, "Real")})
    runs = []
    for _ in range(2):
        inst.setup(0.0)
        inst.exit_initialization()
        runs.append(_run(inst, desc, 4, inputs=[1.0, 2.0, 3.0, 4.0]))
        inst.terminate()
        inst.free()
    assert_array_equal(runs[0], 1.0 + H * np.cumsum([1.0, 2.0, 3.0, 4.0]))
    assert_array_equal(runs[1], runs[0])


def test_two_instances_of_one_fmu_keep_separate_states(fmus):
    desc = read_description(fmus["Accumulator"], component="acc")
    a = FmuInstance(desc, "a", parameters={"x0": ParameterValue("x0", 1.0, "Real")})
    b = FmuInstance(desc, "b", parameters={"x0": ParameterValue("x0", -5.0, "Real")})
    for inst in (a, b):
        inst.setup(0.0)
        inst.exit_initialization()
    ya = _run(a, desc, 3, inputs=[1.0, 1.0, 1.0])
    yb = _run(b, desc, 3, inputs=[8.0, 8.0, 8.0])
    assert_array_equal(ya, 1.0 + H * np.arange(1, 4))
    assert_array_equal(yb, -5.0 + 8.0 * H * np.arange(1, 4))
    for inst in (a, b):
        inst.terminate()
        inst.free()


def test_reset_reapplies_parameters(fmus):
    desc = read_description(fmus["Accumulator"], component="acc")
    inst = FmuInstance(desc, "acc", parameters={"x0": ParameterValue("x0", 2.0, "Real")})
    inst.setup(0.0)
    inst.exit_initialization()
    first = _run(inst, desc, 3, inputs=[1.0, 1.0, 1.0])
    inst.reset()
    inst.setup(0.0)
    inst.exit_initialization()
    assert_array_equal(_run(inst, desc, 3, inputs=[1.0, 1.0, 1.0]), first)
    inst.terminate()
    inst.free()


@pytest.mark.parametrize("discard, error, status", [(False, FmuStepError, "fmi2(Error|Fatal)"),
                                                    (True, FmuDiscard, "fmi2Discard")])
def test_do_step_failure_raises_typed_error_with_component_and_time(fmus, discard, error, status):
    desc = read_description(fmus["Failing"], component="bad")
    inst = FmuInstance(desc, "bad", parameters={"discard": ParameterValue("discard", discard, None),
                                                "fail_time": ParameterValue("fail_time", 0.25, None)})
    inst.setup(0.0)
    inst.exit_initialization()
    inst.step(0.0, H)
    inst.step(H, H)
    with pytest.raises(error, match=rf"component 'bad': fmi2DoStep returned {status} at t=0\.25 s"):
        inst.step(2 * H, H)
    inst.free()


def test_bad_parameter_values_are_refused_with_origin(fmus):
    desc = read_description(fmus["Failing"], component="bad")
    bad = {"discard": ParameterValue("discard", "maybe", None, None, "cli")}
    with pytest.raises(WiringError, match=r"component 'bad': parameter 'discard' \(cli\): value 'maybe'"):
        FmuInstance(desc, "bad", parameters=bad)
    with pytest.raises(WiringError, match=r"parameter 'y'.*causality=output"):
        FmuInstance(desc, "bad", parameters={"y": ParameterValue("y", 1.0, "Real")})
    with pytest.raises(WiringError, match=r"parameter 'nope'.*has no variable 'nope'"):
        FmuInstance(desc, "bad", parameters={"nope": ParameterValue("nope", 1.0, "Real")})
