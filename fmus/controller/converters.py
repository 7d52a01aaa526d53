"""ADC/DAC models: clipping to the full-scale range and mid-tread quantization."""

from __future__ import annotations

import numpy as np


def quantize(v, *, bits: int, full_scale: float) -> np.ndarray:
    """Clip ``v`` [V] to ``[-full_scale, full_scale]`` and round to the LSB ``2 full_scale / 2**bits``."""
    lsb = 2.0 * full_scale / 2**bits
    return np.clip(np.round(np.asarray(v, dtype=float) / lsb) * lsb, -full_scale, full_scale)
