"""The controller's extra output delay: the average of the delayed DAC signal, any real delay."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.controller import ControllerParameters
from fmus.controller.sampled import SampledController

TS = 2e-4


def _run(params, y):
    c = SampledController(params)
    out = []
    for k, yk in enumerate(y):
        c.y[:2] = yk
        c.do_step(k * TS, TS)
        out.append(c.outputs()[:2].copy())
    return np.array(out)


@pytest.mark.parametrize("delay_samples", [0.3, 1.0, 2.75])
def test_extra_delay_with_h_equal_ts_interpolates_the_undelayed_output(delay_samples):
    """D = (n + a) Ts: the step [t_k, t_{k+1}] sees c_{k-n} for (1 - a) Ts and c_{k-n-1} for a Ts."""
    rng = np.random.default_rng(3)
    y = rng.normal(scale=1e-5, size=(60, 2))
    ref = _run(ControllerParameters(quantization=False), y)  # c_k
    got = _run(ControllerParameters(quantization=False, extra_delay=delay_samples * TS), y)
    n, a = int(delay_samples), delay_samples - int(delay_samples)
    padded = np.vstack([np.zeros((n + 1, 2)), ref])
    k = np.arange(len(y)) + n + 1
    expected = (1 - a) * padded[k - n] + a * padded[k - n - 1]
    assert_allclose(got, expected, rtol=1e-10, atol=1e-15)


def test_negative_extra_delay_is_refused():
    from fmus.errors import DefinitionError

    with pytest.raises(DefinitionError, match="extra_delay"):
        ControllerParameters(extra_delay=-1e-4)
