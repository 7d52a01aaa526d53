"""Continuous SISO control blocks and their discretization at the controller period.

A block is a dict with a ``type`` key (the law specification's vocabulary):

========================  =====================================================================
``gain``                  ``k``
``pid``                   ``kp + ki/s + kd s/(tf s + 1)`` (thesis eq. 30); ``tf`` [s] defaults to Ts
                          when ``kd != 0``. Also used for Soni's PD and PID (seed 001 eq. 25),
                          whose ideal derivative needs this roll-off to be realizable.
``lowpass``               Butterworth of ``order`` 1-3 at ``frequency_hz`` (-3 dB point)
``notch``                 ``(s^2 + 2 z_z w s + w^2)/(s^2 + 2 z_p w s + w^2)``, ``w = 2 pi frequency_hz``,
                          ``damping`` = z_p (width, default 0.2), ``depth_db`` = 20 log10(z_z/z_p)
                          (default -20 dB); the gain at ``w`` is exactly the depth
``leadlag``               ``gain (s/w_z + 1)/(s/w_p + 1)``; ``zero_rad_s|zero_hz``, ``pole_rad_s|pole_hz``
``viscoelastic3``         three-element (TE/MRPD) law ``(k1 k2 + (k1 + k2) c s)/(k2 + c s)``
``viscoelastic4``         four-element (FE/MRPID) law ``(k1 k2 + (k1 c2 + k2 c1 + k2 c2) s + c1 c2 s^2)
                          /((k2 + c2 s)(tf s + 1))``, ``tf`` defaults to Ts (the seed's law is improper)
``tf``                    continuous ``num``, ``den`` (descending powers of s)
``dtf``                   discrete ``num``, ``den`` in z at the controller period (no conversion)
========================  =====================================================================

Discretization: Tustin, block by block; a notch is prewarped at its centre and a low-pass at its cutoff,
so those frequencies map exactly (the notch depth is kept). Other blocks are not prewarped.
"""

from __future__ import annotations

import math

import control
import numpy as np
from scipy import signal

from fmus.errors import DefinitionError


def _num(block: dict, key: str, default=None, *, field: str) -> float:
    if key not in block:
        if default is None:
            raise DefinitionError(None, f"{field}.{key}", f"{block.get('type')!r} block needs {key!r}")
        return float(default)
    value = block[key]
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DefinitionError(None, f"{field}.{key}", f"must be a finite number, got {value!r}")
    return float(value)


def _freq(block: dict, stem: str, *, field: str) -> float:
    """Angular frequency [rad/s] from ``<stem>_rad_s`` or ``<stem>_hz``."""
    if f"{stem}_rad_s" in block:
        w = _num(block, f"{stem}_rad_s", field=field)
    else:
        w = 2 * math.pi * _num(block, f"{stem}_hz", field=field)
    if w <= 0:
        raise DefinitionError(None, f"{field}.{stem}", f"frequency must be > 0, got {w} rad/s")
    return w


def block_tf(
    block: dict, *, sample_period: float, field: str = "block"
) -> tuple[control.TransferFunction, float | None]:
    """Continuous transfer function of a block and its Tustin prewarp frequency [rad/s] (or None).

    ``dtf`` blocks return a discrete transfer function (``dt = sample_period``) and no prewarp.
    """
    kind = block.get("type")
    if kind == "gain":
        return control.tf([_num(block, "k", field=field)], [1.0]), None
    if kind == "pid":
        kp = _num(block, "kp", 0.0, field=field)
        ki = _num(block, "ki", 0.0, field=field)
        kd = _num(block, "kd", 0.0, field=field)
        tf = _num(block, "tf", sample_period, field=field)
        if kd and tf <= 0:
            raise DefinitionError(None, f"{field}.tf", "derivative filter time must be > 0")
        s = control.tf("s")
        g = control.tf([kp], [1.0])
        if ki:
            g = g + ki / s
        if kd:
            g = g + kd * s / (tf * s + 1)
        return control.minreal(g, verbose=False) if ki and kd else g, None
    if kind == "lowpass":
        order = int(_num(block, "order", 2, field=field))
        if order not in (1, 2, 3):
            raise DefinitionError(None, f"{field}.order", f"low-pass order must be 1, 2 or 3, got {order}")
        style = block.get("style", "butterworth")
        if style != "butterworth":
            raise DefinitionError(None, f"{field}.style", f"only 'butterworth' is supported, got {style!r}")
        w = _freq(block, "frequency", field=field)
        b, a = signal.butter(order, w, analog=True)
        return control.tf(b, a), w
    if kind == "notch":
        w = _freq(block, "frequency", field=field)
        zp = _num(block, "damping", 0.2, field=field)
        depth_db = _num(block, "depth_db", -20.0, field=field)
        if zp <= 0 or depth_db > 0:
            raise DefinitionError(None, field, "notch needs damping > 0 and depth_db <= 0")
        zz = zp * 10 ** (depth_db / 20)
        return control.tf([1.0, 2 * zz * w, w * w], [1.0, 2 * zp * w, w * w]), w
    if kind == "leadlag":
        k = _num(block, "gain", 1.0, field=field)
        wz = _freq(block, "zero", field=field)
        wp = _freq(block, "pole", field=field)
        return control.tf([k / wz, k], [1.0 / wp, 1.0]), None
    if kind == "viscoelastic3":
        k1, k2, c = (_num(block, n, field=field) for n in ("k1", "k2", "c"))
        return control.tf([(k1 + k2) * c, k1 * k2], [c, k2]), None
    if kind == "viscoelastic4":
        k1, k2, c1, c2 = (_num(block, n, field=field) for n in ("k1", "k2", "c1", "c2"))
        tf = _num(block, "tf", sample_period, field=field)
        num = [c1 * c2, k1 * c2 + k2 * c1 + k2 * c2, k1 * k2]
        den = np.polymul([c2, k2], [tf, 1.0])
        return control.tf(num, den), None
    if kind == "tf":
        num, den = block.get("num"), block.get("den")
        if not num or not den or len(num) > len(den):
            raise DefinitionError(None, field, "'tf' block needs proper num/den lists (len(num) <= len(den))")
        return control.tf([float(v) for v in num], [float(v) for v in den]), None
    if kind == "dtf":
        num, den = block.get("num"), block.get("den")
        if not num or not den or len(num) > len(den):
            raise DefinitionError(None, field, "'dtf' block needs causal num/den lists in z")
        return control.tf([float(v) for v in num], [float(v) for v in den], sample_period), None
    raise DefinitionError(
        None,
        f"{field}.type",
        f"unknown block type {kind!r}; known: gain, pid, lowpass, "
        "notch, leadlag, viscoelastic3, viscoelastic4, tf, dtf",
    )


def discretize_block(block: dict, sample_period: float, *, field: str = "block") -> control.StateSpace:
    """Discrete state space of one block at ``sample_period`` [s] (Tustin, prewarped where stated)."""
    g, prewarp = block_tf(block, sample_period=sample_period, field=field)
    if g.dt:  # already discrete
        return control.ss(g)
    if prewarp is not None and prewarp * sample_period >= math.pi:
        raise DefinitionError(
            None,
            field,
            f"frequency {prewarp / (2 * math.pi):.1f} Hz is above the Nyquist "
            f"frequency {0.5 / sample_period:.1f} Hz of the controller",
        )
    gd = control.sample_system(control.ss(g), sample_period, method="tustin", prewarp_frequency=prewarp)
    return gd


def chain(blocks: list[dict], sample_period: float, *, field: str = "blocks") -> control.StateSpace:
    """Series connection of discretized blocks (first block acts first)."""
    sys = control.ss([], [], [], [[1.0]], sample_period)
    for k, block in enumerate(blocks):
        sys = control.series(sys, discretize_block(block, sample_period, field=f"{field}[{k}]"))
    return sys


def chain_continuous(blocks: list[dict], sample_period: float) -> control.TransferFunction:
    """Continuous transfer function of a chain (for analysis; ``dtf`` blocks are not allowed)."""
    g = control.tf([1.0], [1.0])
    for block in blocks:
        gb, _ = block_tf(block, sample_period=sample_period)
        if gb.dt:
            raise DefinitionError(None, "blocks", "a chain with a 'dtf' block has no continuous form")
        g = g * gb
    return g
