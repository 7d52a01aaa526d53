"""The ship reproduction runner samples each law at its own period (``step_s``): with native FMUs it designs the
native controller for that period itself (the FMU built by ``build-fmus`` holds the examples' declared periods only)
and then reproduces the pythonfmu controller, which designs the law at run time."""

import numpy as np
from numpy.testing import assert_allclose


def test_ship_runner_native_controller_at_the_runner_period_equals_pythonfmu(native_examples, built_examples):
    from orchestrator.runners.ship import _is_native, ship_seakeeping

    assert _is_native(native_examples / "ship_rotor" / "resources" / "controller.fmu")
    assert not _is_native(built_examples / "ship_rotor" / "resources" / "controller.fmu")
    kw = {"law": "pd", "duration_s": 0.01, "settle_s": 0.0, "step_s": 1e-5}  # PD needs Ts <= 1e-5 s
    native = ship_seakeeping(native_examples / "ship_rotor", **kw)
    python = ship_seakeeping(built_examples / "ship_rotor", **kw)
    for key in ("max_response_mm", "rms_response_mm", "max_current_a", "rms_current_a"):
        assert np.isfinite(native[key]) and native[key] > 0, key
        assert_allclose(native[key], python[key], rtol=1e-9, err_msg=key)
