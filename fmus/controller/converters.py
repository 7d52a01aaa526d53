"""ADC/DAC models: clipping to the full-scale range and mid-tread quantization."""

from __future__ import annotations

import numpy as np


def quantize(v, *, bits: int, full_scale: float) -> np.ndarray:
    """Clip ``v`` [V] to ``[-full_scale, full_scale]`` and round to the LSB ``2 full_scale / 2**bits``."""
    lsb = 2.0 * full_scale / 2**bits
    # Called several times per controller sample: plain ufuncs in place, not np.clip/np.round (4-10 us each).
    out = np.array(v, dtype=float)  # a copy, also for scalars (0-d)
    out *= 1.0 / lsb
    np.rint(out, out=out)
    out *= lsb
    np.minimum(out, full_scale, out=out)
    np.maximum(out, -full_scale, out=out)
    return out
