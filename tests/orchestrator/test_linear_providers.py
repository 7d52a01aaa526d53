"""The analytic loop refuses, in one clear line, a system whose FMUs have no linear model."""

import pytest
from _ssp_helpers import component, connection, connector, write_ssd

from orchestrator.errors import WiringError
from orchestrator.linear_providers import loop_from_system
from orchestrator.master import load_system


def test_third_party_fmu_without_linear_model_is_named(tmp_path, fmus):
    path = write_ssd(tmp_path / "sys", [
        component("src", fmus["Ramp"], [connector("y", "output")]),
        component("g", fmus["Gain"], [connector("u", "input"), connector("y", "output")]),
    ], [connection("src.y", "g.u"), connection("g.y", "out")], system_connectors=[connector("out", "output")])
    system = load_system(path)
    try:
        with pytest.raises(WiringError, match=r"component 'src'.*no linear model"):
            loop_from_system(system, step_size=0.125)
    finally:
        system.close()
