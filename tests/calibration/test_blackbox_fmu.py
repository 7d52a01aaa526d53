"""``rotorcosim calibrate`` on an HMBTR system whose amplifier is a third-party FMU (issue 5, black boxes).

The "rig" is examples/hmbtr with a truth configuration (a housing mode, or an extra delay), evaluated by its
analytic loop from our own FMUs' providers, plus noise. The system handed to ``calibrate`` is a copy of
examples/hmbtr in which the amplifier is replaced by ``AcmeAmplifier`` (tests/orchestrator/fmu_sources): a
pythonfmu slave with the same physics (linear force law at the HMBTR gains, RK4 current loop) in its own
names, of a kind no provider knows, so its model must be identified by co-simulation. ``calibrate`` receives
only the dataset directory and that system; the truth overrides never reach it.
"""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
from pathlib import Path

import pytest
from _truth import FREQ, H, truth_dataset
from numpy.testing import assert_allclose

from orchestrator.cli import main
from orchestrator.identified_provider import IdentifiedModelWarning
from orchestrator.linear_providers import loop_from_system
from orchestrator.master import load_system

ORCH_TESTS = Path(__file__).resolve().parents[1] / "orchestrator"
ACME_NAMES = {"axis_1.u": "u_1", "axis_1.x": "x_1", "axis_2.u": "u_2", "axis_2.x": "x_2",
              "axis_1.F": "F_1", "axis_2.F": "F_2", "axis_1.i_c": "i_1", "axis_2.i_c": "i_2"}
UNBIASED_NAMES = {"axis_1.u": "u", "axis_1.F": "F"}


def build_test_fmu(name: str, out: Path) -> Path:
    """Build ``tests/orchestrator/fmu_sources/<name>.py`` the way the orchestrator tests' fixture does."""
    spec = importlib.util.spec_from_file_location("_orchestrator_tests_conftest", ORCH_TESTS / "conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module._build(name, out)


def replace_amplifier(src: Path, dst: Path, fmu: Path, names: dict, parameters: dict) -> Path:
    """Copy the HMBTR system ``src`` to ``dst`` with its amplifier component replaced by ``fmu``.

    ``names`` maps our amplifier's connectors to the new FMU's (connections of unmapped ones are dropped);
    the amplifier's parameters in parameters.ssv are replaced by ``parameters``.
    """
    shutil.copytree(src, dst)
    shutil.copy(fmu, dst / "resources" / fmu.name)
    ssd = (dst / "SystemStructure.ssd").read_text()
    block = re.search(r'<ssd:Component name="amplifier".*?</ssd:Component>', ssd, re.S).group(0)
    kinds = dict(re.findall(r'<ssd:Connector name="([^"]+)" kind="(\w+)"><ssc:Real unit="[^"]+"/>', block))
    units = dict(re.findall(r'<ssd:Connector name="([^"]+)" kind="\w+"><ssc:Real unit="([^"]+)"/>', block))
    conns = "".join(f'<ssd:Connector name="{new}" kind="{kinds[old]}"><ssc:Real unit="{units[old]}"/></ssd:Connector>'
                    for old, new in names.items())
    ssd = ssd.replace(block, f'<ssd:Component name="amplifier" source="resources/{fmu.name}">'
                             f"<ssd:Connectors>{conns}</ssd:Connectors></ssd:Component>")

    def connection(m):
        text = m.group(0)
        for side in ("start", "end"):
            hit = re.search(rf'{side}Element="amplifier" {side}Connector="([^"]+)"', text)
            if hit:
                # A third-party amplifier has only its instantaneous force: the user wires it where ours
                # hands the rotor its step-average force.
                key = hit.group(1).replace(".F_mean", ".F")
                if key not in names:
                    return ""
                text = text.replace(hit.group(0), f'{side}Element="amplifier" {side}Connector="{names[key]}"')
        return text

    ssd = re.sub(r"<ssd:Connection [^>]*/>", connection, ssd)
    (dst / "SystemStructure.ssd").write_text(ssd)
    ssv = (dst / "parameters.ssv").read_text()
    ssv = re.sub(r'\s*<ssv:Parameter name="amplifier\.[^"]+">.*?</ssv:Parameter>', "", ssv)
    rows = "".join(f'\n    <ssv:Parameter name="amplifier.{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>'
                   for k, v in parameters.items())
    (dst / "parameters.ssv").write_text(ssv.replace("<ssv:Parameters>", "<ssv:Parameters>" + rows, 1))
    return dst


def acme_parameters(example: Path) -> dict:
    """The vendor's data for the HMBTR actuator: our amplifier's linear gains as the example sets them."""
    from fmus.amplifier import AmplifierParameters, linear_gains

    text = (example / "parameters.ssv").read_text()
    values = {k: (float(v) if kind == "Real" else v) for k, kind, v in
              re.findall(r'name="amplifier\.(\w+)"><ssv:(Real|String) value="([^"]+)"', text)}
    p = AmplifierParameters.from_fmu_parameters(values)
    k_i, k_x = linear_gains(p)
    return {"transconductance": p.amplifier_gain, "bandwidth": p.bandwidth_hz, "force_constant": k_i,
            "magnet_stiffness": -k_x}


@pytest.fixture(scope="module")
def systems(built_examples, tmp_path_factory):
    """``{"hmbtr": ours, "acme": with the third-party amplifier, "unbiased": with a nonlinear one}``."""
    root = tmp_path_factory.mktemp("blackbox")
    hmbtr = built_examples / "hmbtr"
    acme = build_test_fmu("AcmeAmplifier", root / "fmus")
    unbiased = build_test_fmu("UnbiasedActuator", root / "fmus")
    # Our system with the amplifier's instantaneous force wired to the rotor, as the black boxes are: the
    # "rig" data come from it too, so model and rig share the coupling and differ only by the effect.
    held = root / "hmbtr_F"
    shutil.copytree(hmbtr, held)
    ssd = held / "SystemStructure.ssd"
    ssd.write_text(re.sub(r'(startElement="amplifier" startConnector="axis_\d)\.F_mean"', r'\1.F"', ssd.read_text()))
    return {"hmbtr": hmbtr, "hmbtr_F": held,
            "acme": replace_amplifier(hmbtr, root / "acme", acme, ACME_NAMES, acme_parameters(hmbtr)),
            "unbiased": replace_amplifier(hmbtr, root / "unbiased", unbiased, UNBIASED_NAMES, {})}


def _calibrate(system_dir, data, out, capsys):
    """Run the CLI; return its JSON and the identification warnings it gave."""
    with pytest.warns(IdentifiedModelWarning) as said:
        rc = main(["calibrate", str(system_dir), "--data", str(data), "--out", str(out), "--scheduler",
                   "serial", "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    return json.loads(captured.out), " ".join(str(w.message) for w in said)


@pytest.mark.filterwarnings("ignore::orchestrator.identified_provider.IdentifiedModelWarning")
def test_black_box_loop_equals_the_physics_loop(systems):
    """Before any calibration: the loop with the identified third-party amplifier is our loop (same physics)."""
    out = {}
    for key in ("hmbtr_F", "acme"):
        system = load_system(systems[key])
        try:
            spec = loop_from_system(system, step_size=H, algorithm="gauss_seidel")
        finally:
            system.close()
        out[key] = spec.frf(FREQ, [(i, o) for i in ("exc_DE_x", "exc_NDE_x") for o in ("y_DE_x", "y_NDE_x")])
        if key == "acme":
            amp = spec.component("amplifier")
            assert amp.tags == {} and amp.metadata["identified"]["model_name"] == "AcmeAmplifier"
    # RK4 current loop against our exact exponential: ~1e-9; the closed loop amplifies it near resonances.
    assert_allclose(out["acme"], out["hmbtr_F"], rtol=1e-6)


def test_housing_mode_is_found_through_a_black_box_amplifier(systems, tmp_path, capsys):
    truth = {"rotor.pedestal.AMB_NDE.mass": 5.0, "rotor.pedestal.AMB_NDE.frequency_hz": 150.0,
             "rotor.pedestal.AMB_NDE.damping_ratio": 0.04}
    data = truth_dataset(systems["hmbtr_F"], tmp_path / "data", truth)
    r, said = _calibrate(systems["acme"], data, tmp_path / "cal", capsys)
    first = r["effects"][0]
    assert first["type"] == "housing_mode" and "AMB_NDE" in first["target"]
    assert_allclose(first["parameters"]["frequency_hz"], 150.0, rtol=0.03)
    assert r["error_after"] <= 0.2 * r["error_before"]
    assert r["error_after_reloaded"] == pytest.approx(r["error_after"], rel=1e-6)
    ident = r["identified_components"]["amplifier"]
    assert ident["model_name"] == "AcmeAmplifier" and ident["fit_error"] < 1e-6
    assert "'amplifier'" in said and "identified by co-simulation" in said          # said to the user
    assert "identified by co-simulating it alone" in (tmp_path / "cal" / "report.md").read_text()
    assert not any("amplifier" in e["target"] for e in r["effects"])              # untagged: never a target


def test_extra_delay_is_found_through_a_black_box_amplifier(systems, tmp_path, capsys):
    data = truth_dataset(systems["hmbtr_F"], tmp_path / "data", {"controller.extra_delay": 120e-6})
    r, _ = _calibrate(systems["acme"], data, tmp_path / "cal", capsys)
    first = r["effects"][0]
    # With the controller's sampled-data timing a DAC delay and a sensor transport delay give the same FRFs
    # from the excitation (added to the command) to the sensors: either is the right answer, the other named.
    if first["type"] == "sensor_delay":
        delay = next(a for a in first["alternatives"] if a["type"] == "time_delay")
    else:
        assert first["type"] == "time_delay"
        delay = first
    # The controller delay found (directly, or as the alternative named beside a sensor delay).
    assert abs(delay["parameters"]["delay"] - 120e-6) < 20e-6
    assert r["error_after"] <= 0.2 * r["error_before"]


def test_nonlinear_black_box_gives_one_clear_line(systems, tmp_path, capsys):
    data = truth_dataset(systems["hmbtr_F"], tmp_path / "data", {})
    rc = main(["calibrate", str(systems["unbiased"]), "--data", str(data), "--out", str(tmp_path / "cal"),
               "--scheduler", "serial"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert re.match(r"rotorcosim calibrate: error: component 'amplifier' \(UnbiasedActuator\): not linear", err[-1])
