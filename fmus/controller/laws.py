"""Control-law specifications -> discrete state space at the controller period.

The law (the ``law`` string parameter, JSON or TOML) is one of:

``kind = "siso"``
    Independent channels. ``channels = [1, 2]`` (indices 1..4); ``blocks = [...]`` applied to every
    channel, or ``channel_blocks = {"1": [...], "2": [...]}`` per channel (block vocabulary in
    :mod:`fmus.controller.blocks`).
``kind = "modal"``
    ``channels = [DE, NDE]``; ``amb_distances = [L_DE, L_NDE]``, ``sensor_distances = [L_S_DE,
    L_S_NDE]`` [m] from the mass centre; ``translation = [...]`` and ``tilt = [...]`` block chains
    (``G_xc``, ``G_theta``); optional ``kx_compensation = {k_x [N/m] (< 0), k_i [N/A], k_a [A/V]}``
    (:mod:`fmus.controller.modal`).
``kind = "state_space"``
    ``channels = [...]``; ``A, B, C, D`` (lists of rows); ``domain = "discrete"`` (at the controller
    period) or ``"continuous"`` (discretized by Tustin).

Optional for every kind: ``gain_units = "V/V"`` (default: sensor volts to control volts) or ``"A/m"``
(displacement to current, as in Soni et al.; then ``amplifier_gain`` [A/V] is required and the law is
scaled by ``1 / (k_a k_s)``).

Sign: a law ``G`` is the restoring law; the controller applies negative feedback, ``u = -G v``.
:func:`controller_discrete_ss` includes that sign, so its ``(Ad, Bd, Cd, Dd)`` map the sensor volts of
the used channels straight to their control volts (before the DAC and the excitation).
"""

from __future__ import annotations

import control
import numpy as np

from fmus.controller.blocks import chain, chain_continuous
from fmus.controller.modal import compensation_gain, transformation
from fmus.controller.parameters import N_CHANNELS, ControllerParameters
from fmus.errors import DefinitionError


def controller_channels(params: ControllerParameters) -> tuple[int, ...]:
    """The channels (1-based) the law reads and drives."""
    spec = params.law_spec()
    channels = spec.get("channels")
    if not isinstance(channels, list) or not channels:
        raise DefinitionError(None, "law.channels", "must be a non-empty list of channel indices 1..4")
    if any(not isinstance(c, int) or not 1 <= c <= N_CHANNELS for c in channels) or len(set(channels)) != len(
        channels
    ):
        raise DefinitionError(
            None, "law.channels", f"channels must be distinct integers in 1..{N_CHANNELS}, got {channels}"
        )
    if spec["kind"] == "modal" and len(channels) != 2:
        raise DefinitionError(None, "law.channels", "a modal law uses exactly two channels [DE, NDE]")
    return tuple(channels)


def _blocks_for(spec: dict, channel: int) -> list[dict]:
    per = spec.get("channel_blocks", {})
    if str(channel) in per:
        return per[str(channel)]
    if "blocks" in spec:
        return spec["blocks"]
    raise DefinitionError(None, "law", f"no blocks for channel {channel} (give 'blocks' or 'channel_blocks')")


def _scale(params: ControllerParameters, spec: dict) -> float:
    units = spec.get("gain_units", "V/V")
    if units == "V/V":
        return 1.0
    if units == "A/m":
        k_a = spec.get("amplifier_gain")
        if not isinstance(k_a, (int, float)) or k_a <= 0:
            raise DefinitionError(
                None, "law.amplifier_gain", "gain_units 'A/m' needs amplifier_gain [A/V] > 0"
            )
        return 1.0 / (k_a * params.sensor_gain)
    raise DefinitionError(None, "law.gain_units", f"must be 'V/V' or 'A/m', got {units!r}")


def _modal_matrices(spec: dict) -> tuple[np.ndarray, np.ndarray]:
    try:
        T = transformation(*spec["amb_distances"])
        Ts_m = transformation(*spec["sensor_distances"])
    except (KeyError, TypeError, ValueError):
        raise DefinitionError(
            None, "law", "modal law needs amb_distances and sensor_distances = [L_DE, L_NDE] in m"
        ) from None
    return T, Ts_m


def restoring_law(params: ControllerParameters) -> control.StateSpace:
    """The law ``G`` (discrete, dt = Ts) from sensor volts to control volts, before the feedback sign."""
    spec = params.law_spec()
    Ts = params.sample_period
    channels = controller_channels(params)
    kind = spec["kind"]
    if kind == "siso":
        parts = [chain(_blocks_for(spec, c), Ts, field=f"law.channel_blocks.{c}") for c in channels]
        g = control.append(*parts)
    elif kind == "modal":
        T, Ts_m = _modal_matrices(spec)
        gx = chain(spec.get("translation", []), Ts, field="law.translation")
        gt = chain(spec.get("tilt", []), Ts, field="law.tilt")
        gm = control.append(gx, gt)
        Ti, Tsi = np.linalg.inv(T).T, np.linalg.inv(Ts_m)
        A, B, C, D = (np.asarray(m) for m in (gm.A, gm.B, gm.C, gm.D))
        B, C, D = B @ Tsi, Ti @ C, Ti @ D @ Tsi
        comp = spec.get("kx_compensation")
        if comp:
            try:
                K = compensation_gain(
                    float(comp["k_x"]), float(comp["k_a"]), float(comp["k_i"]), params.sensor_gain, T, Ts_m
                )
            except (KeyError, TypeError, ValueError):
                raise DefinitionError(None, "law.kx_compensation", "needs numbers k_x, k_i, k_a") from None
            # u = -G v must contain +u_comp, hence G gets -K.
            D = D - K
        g = control.ss(A, B, C, D, Ts)
    elif kind == "state_space":
        try:
            A, B, C, D = (np.atleast_2d(np.asarray(spec[k], dtype=float)) for k in ("A", "B", "C", "D"))
            g = control.ss(A, B, C, D, Ts if spec.get("domain", "discrete") == "discrete" else 0)
        except (KeyError, ValueError) as exc:
            raise DefinitionError(
                None, "law", f"state_space law needs consistent A, B, C, D: {exc}"
            ) from None
        if not g.dt:
            g = control.sample_system(g, Ts, method="tustin")
        if g.ninputs != len(channels) or g.noutputs != len(channels):
            raise DefinitionError(
                None,
                "law",
                f"state_space law has {g.ninputs} inputs/{g.noutputs} outputs for {len(channels)} channels",
            )
    else:
        raise DefinitionError(None, "law.kind", f"unknown law kind {kind!r}; known: siso, modal, state_space")
    return g * _scale(params, spec)


def controller_discrete_ss(params: ControllerParameters):
    """``(Ad, Bd, Cd, Dd, Ts)``: sensor volts of the used channels -> control volts, ``u = -G v``.

    ``x[k+1] = Ad x[k] + Bd v[k]``, ``u[k] = Cd x[k] + Dd v[k]``; arrays (n, n), (n, m), (m, n), (m, m)
    with ``m = len(controller_channels(params))``; ``Ts`` [s]. Converters and delay are not included.
    """
    g = restoring_law(params)
    A, B, C, D = (
        np.array(m, dtype=float).reshape(s)
        for m, s in (
            (g.A, (g.nstates, g.nstates)),
            (g.B, (g.nstates, g.ninputs)),
            (g.C, (g.noutputs, g.nstates)),
            (g.D, (g.noutputs, g.ninputs)),
        )
    )
    return A, B, -C, -D, params.sample_period


def controller_ss(params: ControllerParameters) -> control.StateSpace:
    """:func:`controller_discrete_ss` as a python-control discrete system (dt = Ts)."""
    A, B, C, D, Ts = controller_discrete_ss(params)
    channels = controller_channels(params)
    return control.ss(
        A, B, C, D, Ts, inputs=[f"v_{c}" for c in channels], outputs=[f"u_{c}" for c in channels]
    )


def siso_continuous_tf(params: ControllerParameters, channel: int) -> control.TransferFunction:
    """Continuous restoring law of one channel of a ``siso`` law (for checking the discretization)."""
    spec = params.law_spec()
    if spec["kind"] != "siso":
        raise DefinitionError(None, "law.kind", "siso_continuous_tf needs a siso law")
    return chain_continuous(_blocks_for(spec, channel), params.sample_period) * _scale(params, spec)
