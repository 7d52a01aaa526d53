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
