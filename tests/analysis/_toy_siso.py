"""A SISO loop with a closed-form answer: first-order discrete plant under a static gain controller.

Plant (read-after-step form): ``x_{k+1} = a x_k + b u_k``, ``y = x``, so ``P(z) = b / (z - a)``; controller
``u = -k y + exc`` (no state, direct feedthrough). Under the Gauss-Seidel master with the order (plant,
controller) the controller reads ``y_{k+1}`` after the plant's step and the plant steps with ``u_k``: the loop
gain is ``L(z) = k P(z)`` and the sensitivity ``u / exc = 1 / (1 + L)``. A force added at the plant input is
a system input, which the Gauss-Seidel master applies at ``t_{k+1}`` to the step from ``t_k``: the
compliance is ``y / F = z P / (1 + L)`` (one step of phase lead, same magnitude).
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from orchestrator.calibration.loop_model import ComponentModel, LoopSpec
from orchestrator.linear_system import DiscreteComponent, LinearConnection

H = 1e-3


def _plant(params, h):
    return DiscreteComponent(
        "plant", np.array([[params["a"]]]), np.array([[params["b"]]]), np.eye(1), np.zeros((1, 1)), ("F",), ("x",)
    )


def _controller(params, h):
    return DiscreteComponent(
        "controller",
        np.zeros((0, 0)),
        np.zeros((0, 2)),
        np.zeros((1, 0)),
        np.array([[-params["k"], 1.0]]),
        ("ch_1.y", "ch_1.exc"),
        ("ch_1.u",),
    )


def toy_loop(a=0.95, b=0.02, k=4.0) -> LoopSpec:
    comps = (
        ComponentModel("plant", "toy", MappingProxyType({"a": a, "b": b}), _plant),
        ComponentModel("controller", "toy", MappingProxyType({"k": k}), _controller),
    )
    conns = (
        LinearConnection(("plant", "x"), ("controller", "ch_1.y")),
        LinearConnection(("controller", "ch_1.u"), ("plant", "F")),
    )
    return LoopSpec(
        comps,
        conns,
        {"exc": ((("controller", "ch_1.exc"), 1.0),)},
        {"y": (("plant", "x"), 1.0)},
        H,
        algorithm="gauss_seidel",
        order=("plant", "controller"),
    )


def closed_form(f_hz, a=0.95, b=0.02, k=4.0):
    """``(S, compliance)`` at ``f_hz`` from ``P(z) = b / (z - a)``."""
    z = np.exp(2j * np.pi * np.asarray(f_hz) * H)
    P = b / (z - a)
    return 1.0 / (1.0 + k * P), z * P / (1.0 + k * P)
