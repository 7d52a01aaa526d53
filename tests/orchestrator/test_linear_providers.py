"""The analytic loop of FMUs without a provider: identified by co-simulation, and named."""

import pytest
from _ssp_helpers import component, connection, connector, write_ssd

from orchestrator.identified_provider import IdentifiedModelWarning
from orchestrator.linear_providers import loop_from_system
from orchestrator.master import load_system


def test_third_party_fmus_without_a_provider_are_identified_and_named(tmp_path, fmus):
    path = write_ssd(tmp_path / "sys", [
        component("src", fmus["Ramp"], [connector("y", "output")]),
        component("g", fmus["Gain"], [connector("u", "input"), connector("y", "output")]),
    ], [connection("src.y", "g.u"), connection("g.y", "out")], system_connectors=[connector("out", "output")])
    system = load_system(path)
    try:
        with pytest.warns(IdentifiedModelWarning) as caught:
            loop_from_system(system, step_size=0.125)
    finally:
        system.close()
    said = " ".join(str(w.message) for w in caught)
    assert "component 'src'" in said and "component 'g'" in said and "identified by co-simulation" in said


def test_a_step_that_does_not_divide_the_controller_period_is_refused(built_examples):
    from orchestrator.errors import WiringError

    system = load_system(built_examples / "hmbtr")
    try:
        spec = loop_from_system(system, step_size=7e-5, algorithm="gauss_seidel")
        with pytest.raises(WiringError, match=r"does not divide the controller period sample_period = 0.0002 s; "
                                              r"use a step Ts/N"):
            spec.state_space()
        assert loop_from_system(system, step_size=2e-4 / 3, algorithm="gauss_seidel").periodic_system().period == 3
    finally:
        system.close()


def test_a_delay_longer_than_ten_periods_is_refused_naming_it(built_examples):
    from orchestrator.errors import WiringError

    system = load_system(built_examples / "hmbtr", overrides={"controller.extra_delay": 2.2e-3})
    try:
        with pytest.raises(WiringError, match="extra_delay: must be a finite number in"):
            loop_from_system(system, step_size=5e-5, algorithm="gauss_seidel").state_space()
    finally:
        system.close()
