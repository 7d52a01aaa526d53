"""Identification of an FMU's linear model by co-simulating it alone (orchestrator/identified_provider.py).

Our own FMUs, treated as black boxes, must give back their providers' models: the amplifier (nonlinear
push-pull force law, linearized about its bias) and the controller (held outputs, delays, notches), alone and
inside the HMBTR loop. FMUs that are not linear time-invariant at the communication step, or unstable, are
refused in one line naming the component.
"""

from __future__ import annotations

import importlib.util
import pickle
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from orchestrator import linear_providers
from orchestrator.identified_provider import (
    IdentificationError,
    IdentifiedBuilder,
    IdentifiedModelWarning,
    component_frf,
    identify_fmu,
)
from orchestrator.linear_providers import PROVIDERS, fmu_kind, loop_from_system
from orchestrator.master import load_system
from orchestrator.ssp import ParameterValue

H = 2e-4
FREQ = np.geomspace(1.0, 2400.0, 150)
CONNECTED = ("axis_1", "axis_2", "ch_1", "ch_2")
NO_QUANTIZATION = {"controller.quantization": False}  # 16-bit converters are not linear at any amplitude


def _build(name: str, out: Path) -> Path:
    spec = importlib.util.spec_from_file_location("_orchestrator_tests_conftest",
                                                  Path(__file__).parent / "conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module._build(name, out)


@pytest.fixture(scope="module")
def test_fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("identified_fmus")
    return {name: _build(name, out) for name in ("AcmeAmplifier", "UnbiasedActuator", "Bilinear", "Gain")}


@pytest.fixture(scope="module")
def hmbtr(built_examples):
    system = load_system(built_examples / "hmbtr", overrides=NO_QUANTIZATION)
    yield system
    system.close()


def _provider_model(system, name):
    """The provider's DiscreteComponent of component ``name``, from the SSP's parameters."""
    c = next(c for c in system.structure.components if c.name == name)
    prov = PROVIDERS[fmu_kind(c.source)]
    _, _, starts = linear_providers._fmu_inputs_outputs(c.source)
    params = {k: v for k, v in starts.items() if v is not None}
    params.update({k: v.value for k, v in system.structure.parameters[name].items()})
    return c.source, prov.build(prov.resolve(params, c.source), H, c.source)


def _channel_errors(ident, ref):
    """Per channel: max |H_identified - H_provider| over frequency / max of the channel's |H_provider|."""
    ii = [ref.inputs.index(n) for n in ident.inputs]
    oo = [ref.outputs.index(n) for n in ident.outputs]
    Href = component_frf(ref, FREQ, H)[:, oo][:, :, ii]
    Hid = component_frf(ident, FREQ, H)
    peak = np.abs(Href).max(axis=0)
    # Channels the provider has as exact zeros are compared with the output's largest channel.
    scale = np.where(peak > 0, peak, peak.max(axis=1, keepdims=True))
    return np.abs(Hid - Href).max(axis=0) / scale


@pytest.mark.parametrize("name, tol", [
    # The push-pull force is cubic in x about the bias: the x pulse is reduced to 1 um, where the linearization
    # error is ~3e-6 (measured 3.1e-6); u enters linearly (measured 1e-12).
    ("amplifier", 1e-5),
    # Linear once the converters are ideal: rounding only (measured 1.5e-9 on ch_k.exc -> ch_k.u).
    ("controller", 1e-8),
])
def test_own_fmu_as_black_box_gives_its_provider_frf(hmbtr, name, tol):
    fmu, ref = _provider_model(hmbtr, name)
    ins = tuple(n for n in ref.inputs if n.split(".")[0] in CONNECTED)
    outs = tuple(n for n in ref.outputs if n.split(".")[0] in CONNECTED)
    ident = identify_fmu(fmu, hmbtr.structure.parameters[name], H, inputs=ins, outputs=outs, name=name)
    assert ident.component.name == name and (ident.component.inputs, ident.component.outputs) == (ins, outs)
    assert np.all(ident.component.D == 0)          # feedthrough and held outputs live in C B
    err = _channel_errors(ident.component, ref)
    assert err.max() < tol, f"worst channel error {err.max():.3g}"
    assert ident.fit_error < 10 * tol


@pytest.mark.parametrize("algorithm", ["gauss_seidel", "jacobi"])
def test_loop_with_identified_components_equals_the_provider_loop(hmbtr, monkeypatch, algorithm):
    """The HMBTR loop with the amplifier and the controller identified is the provider loop (both couplings)."""
    channels = [(i, o) for i in ("exc_DE_x", "exc_NDE_x", "F_DE_x") for o in ("y_DE_x", "y_NDE_x")]
    ref = loop_from_system(hmbtr, step_size=H, algorithm=algorithm).frf(FREQ, channels)
    monkeypatch.delitem(PROVIDERS, "amplifier")
    monkeypatch.delitem(PROVIDERS, "controller")
    with pytest.warns(IdentifiedModelWarning) as said:
        spec = loop_from_system(hmbtr, step_size=H, algorithm=algorithm)
    for name in ("amplifier", "controller"):
        assert any(f"component {name!r}: FMU model {name!r} has no linear provider; identified by co-simulation"
                   in str(w.message) for w in said)
    assert {c.name: c.tags for c in spec.components if c.name != "rotor"} == {"amplifier": {}, "controller": {}}
    got = spec.frf(FREQ, channels)
    # Per channel, relative to its peak: measured 8e-8 (the amplifier's x linearization at 1 um), both couplings.
    err = np.abs(got - ref).max(axis=0) / np.abs(ref).max(axis=0)
    assert err.max() < 1e-6, err


def test_direct_feedthrough_is_read_after_the_step(test_fmus):
    """``y = k u`` evaluated when read: the master reads ``k u_k`` after the step from t_k, i.e. ``k z^-1``."""
    ident = identify_fmu(test_fmus["Gain"], {"k": 2.5}, 0.125, name="g")
    assert ident.order == 1
    f = np.linspace(0.1, 3.9, 7)
    assert_allclose(component_frf(ident.component, f, 0.125), 2.5 * np.exp(-2j * np.pi * f * 0.125)[:, None, None],
                    rtol=1e-12)


def test_identification_is_cached_and_its_builder_pickles(test_fmus):
    params = {"transconductance": 0.6, "bandwidth": 1350.0, "force_constant": 4.43, "magnet_stiffness": 2767.0}
    fmu = test_fmus["AcmeAmplifier"]
    first = identify_fmu(fmu, params, H, name="a")
    again = identify_fmu(fmu, {k: ParameterValue(k, v) for k, v in params.items()}, H, name="b")
    assert again.component.name == "b" and again.component.A is first.component.A   # not run again
    other = identify_fmu(fmu, {**params, "bandwidth": 500.0}, H, name="a")
    assert other.component.A is not first.component.A
    pole = np.sort(np.abs(np.linalg.eigvals(other.component.A)))[-1]
    assert pole == pytest.approx(np.exp(-2 * np.pi * 500.0 * H), rel=1e-7)   # the current loop's pole
    build = IdentifiedBuilder(fmu, "a", tuple(sorted(params.items())), first.component.inputs,
                              first.component.outputs, H, first)
    clone = pickle.loads(pickle.dumps(build))
    assert clone == build and hash(clone) == hash(build)
    assert_allclose(clone({}, H).A, first.component.A)


def test_nonlinear_fmu_is_refused_naming_it(test_fmus):
    with pytest.raises(IdentificationError, match=r"^component 'act' \(UnbiasedActuator\): not linear time-"
                       r"invariant .* pulse on 'u' changes by 50 %"):
        identify_fmu(test_fmus["UnbiasedActuator"], {}, H, name="act")


def test_cross_input_nonlinearity_fails_the_validation_run(test_fmus):
    with pytest.raises(IdentificationError, match=r"^component 'mix' \(Bilinear\): identified model \(order 1\) "
                       r"misses a validation run"):
        identify_fmu(test_fmus["Bilinear"], {"k": 1000.0}, H, name="mix")
    ok = identify_fmu(test_fmus["Bilinear"], {"k": 0.0}, H, name="mix")
    assert ok.order == 1 and ok.fit_error < 1e-12   # y_(k+1) = u1_k + u2_k: one delay state


def test_unstable_fmu_is_refused_naming_it(test_fmus):
    params = {"transconductance": 0.6, "bandwidth": -50.0, "force_constant": 4.43, "magnet_stiffness": 0.0}
    with pytest.raises(IdentificationError, match=r"^component 'amp' \(AcmeAmplifier\): unstable by itself"):
        identify_fmu(test_fmus["AcmeAmplifier"], params, H, name="amp", inputs=("u_1",), outputs=("i_1",))


def test_sampled_fmu_off_its_period_is_refused(hmbtr):
    """The controller sampling every 2 h is periodic, not time-invariant, at the step h."""
    fmu, _ = _provider_model(hmbtr, "controller")
    params = {**hmbtr.structure.parameters["controller"], "sample_period": ParameterValue("sample_period", 2 * H)}
    with pytest.raises(IdentificationError, match=r"component 'controller'.*pulse on 'ch_1.y'"):
        identify_fmu(fmu, params, H, name="controller", inputs=("ch_1.y",), outputs=("ch_1.u",))
