"""The HMBTR loop through the project's master with the native rotor (and with every FMU native): same
results as with the pythonfmu FMUs; the linear providers recognise the native rotor; a bad parameter or a
broken FMU is reported naming the component."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]  # the repository (not from conftest: other folders have one)



@pytest.fixture(scope="module")
def systems(tmp_path_factory, native_rotor, twin_rotor):
    """Copies of examples/hmbtr: rotor native / rotor pythonfmu (amplifier, controller pythonfmu) / all native."""
    from fmus.build import build_fmu

    root = tmp_path_factory.mktemp("hmbtr")
    shared = root / "shared"
    for kind in ("amplifier", "controller"):
        build_fmu(kind, shared)
    out = {}
    for label, rotor in (("native", native_rotor), ("python", twin_rotor)):
        system = root / label
        shutil.copytree(ROOT / "examples/hmbtr", system, ignore=shutil.ignore_patterns("resources", "*.fmu"))
        shutil.copytree(shared, system / "resources")
        shutil.copy2(rotor, system / "resources" / "hmbtr_rotor.fmu")
        out[label] = system
    # every FMU native (the amplifier and controller kinds of fmus/native, linux64 only here)
    from fmus.native.kinds import build_native_fmu

    system = root / "all_native"
    shutil.copytree(out["native"], system)
    for kind in ("amplifier", "controller"):
        extra = {"ssp_files": [ROOT / "examples/hmbtr/SystemStructure.ssd", *(ROOT / "examples/hmbtr").glob("*.ssv")]} \
            if kind == "controller" else {}
        build_native_fmu(kind, system / "resources", platforms=("linux64",), **extra)
    out["all_native"] = system
    return out


def _run(system, *extra, out, capsys):
    """``rotorcosim run`` in-process; returns (exit code, stderr)."""
    from orchestrator.cli import main

    capsys.readouterr()
    code = main(["run", str(system), "--stop-time", "0.02", "--record", "rotor.AMB_DE.x",
                 "--record", "rotor.sensor_NDE.x", "--record", "controller.ch_1.u", *extra, "--out", str(out)])
    return code, capsys.readouterr().err


def _csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return np.array([[float(v) for v in r] for r in rows[1:] if r and not r[0].startswith("#")])


def test_hmbtr_loop_on_native_fmus_equals_the_pythonfmu_loop(systems, tmp_path, capsys):
    """100 steps of the closed loop with an unbalance-free levitation from the example's parameters."""
    runs = {}
    for label, system in systems.items():
        code, err = _run(system, "--param", "rotor.initial.AMB_DE.x=2e-5", out=tmp_path / f"{label}.csv",
                         capsys=capsys)
        assert code == 0, err[-1000:]
        runs[label] = _csv(tmp_path / f"{label}.csv")
    b = runs["python"]
    assert b.shape[0] >= 100 and b.shape[1] == 4  # time + 3 recorded channels
    np.testing.assert_array_equal(b[:, 0], runs["native"][:, 0])
    scale = np.abs(b[:, 1:]).max(axis=0)
    assert scale.min() > 0  # every recorded channel moves
    for label in ("native", "all_native"):  # native rotor; rotor, amplifier and controller native
        a = runs[label]
        assert a.shape == b.shape
        assert (np.abs(a[:, 1:] - b[:, 1:]).max(axis=0) / scale).max() <= 1e-12, label


def test_master_names_the_component_of_a_bad_parameter(systems, tmp_path, capsys):
    code, err = _run(systems["native"], "--param", "rotor.modal_damping_scale=nan", out=tmp_path / "bad.csv",
                     capsys=capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert "component 'rotor'" in lines[0] and "parameter modal_damping_scale = nan is not finite" in lines[0]


def test_linear_providers_know_the_native_rotor(native_rotor, twin_rotor):
    from orchestrator.linear_providers import _rotor_nominal, fmu_kind

    assert fmu_kind(native_rotor) == fmu_kind(twin_rotor) == "rotor"
    a, b = _rotor_nominal(native_rotor), _rotor_nominal(twin_rotor)
    np.testing.assert_array_equal(a.A0, b.A0)
    assert a.inputs == b.inputs and a.outputs == b.outputs


def test_build_any_dispatches_on_native(tmp_path):
    import zipfile

    from fmus.build import build_any

    def tool(fmu):
        with zipfile.ZipFile(fmu) as z:
            return b'generationTool="rotorcosim native"' in z.read("modelDescription.xml")

    assert tool(build_any("support", tmp_path / "n", native=True, platforms=("linux64",)))
    assert not tool(build_any("support", tmp_path / "p"))


def test_master_reports_the_fmus_reason_for_a_failed_instantiation(systems, tmp_path, capsys):
    """A native rotor FMU whose resources/model.rcn is missing: the master quotes the FMU's reason."""
    import zipfile

    system = tmp_path / "broken"
    shutil.copytree(systems["native"], system)
    fmu = system / "resources" / "hmbtr_rotor.fmu"
    with zipfile.ZipFile(systems["native"] / "resources" / "hmbtr_rotor.fmu") as src, \
            zipfile.ZipFile(fmu, "w") as dst:
        for name in src.namelist():
            if name != "resources/model.rcn":
                dst.writestr(name, src.read(name))
    code, err = _run(system, out=tmp_path / "bad.csv", capsys=capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "component 'rotor': fmi2Instantiate failed" in lines[0]
    assert "missing or unreadable resources folder" in lines[0]


@pytest.mark.parametrize(("flags", "native"), [((), True), (("--native",), True), (("--python",), False)])
def test_build_fmus_cli_builds_native_by_default(monkeypatch, tmp_path, flags, native):
    """``rotorcosim build-fmus`` (and ``--native``) reach build_all(native=True) and install_fmus(native=True);
    ``--python`` builds pythonfmu."""
    import fmus.build
    import orchestrator.examples
    from orchestrator.cli import main

    seen = {}
    monkeypatch.setattr(fmus.build, "build_all",
                        lambda out, rotors=(), native=False, **kw: seen.update(build=native) or [])
    monkeypatch.setattr(orchestrator.examples, "install_fmus",
                        lambda b, e, native=False: seen.update(install=native) or [])
    (tmp_path / "examples").mkdir()
    assert main(["build-fmus", *flags, "--out", str(tmp_path / "b"), "--examples", str(tmp_path / "examples")]) == 0
    assert seen == {"build": native, "install": native}


def test_install_fmus_keeps_the_python_rotor_where_the_base_rotates(monkeypatch, tmp_path):
    """Examples whose SSD drives base.w*/base.alphaz get the pythonfmu rotor under ``native=True``."""
    import orchestrator.examples as examples

    calls = {}

    def fake_build(kind, out, *, native=False, rotor_definition=None, name=None):
        calls[name] = native
        path = out / f"{name}.fmu"
        path.write_bytes(b"")
        return path

    monkeypatch.setattr(examples, "build_any", fake_build)
    for name, connector in (("fixed", "base.ax"), ("rolling", "base.wz")):
        ex = tmp_path / "examples" / name
        ex.mkdir(parents=True)
        (ex / "rotor.toml").write_text("")
        (ex / "SystemStructure.ssd").write_text(
            f'<ssd:Component name="rotor" source="resources/{name}_rotor.fmu"/>'
            f'<ssd:Connection startConnector="a" endElement="rotor" endConnector="{connector}"/>')
    (tmp_path / "build").mkdir()
    examples.install_fmus(tmp_path / "build", tmp_path / "examples", native=True)
    assert calls == {"fixed_rotor": True, "rolling_rotor": False}
