"""Registry of the native FMU kinds: ``KINDS = {kind: builder}``.

A builder is ``builder(out_dir, *, name=None, **model_inputs) -> Path`` (the written ``.fmu``); each lives
in its own module ``fmus/native/<kind>.py`` and is imported only when used. A kind registers itself by
adding one line here.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

#: kind -> "module:function" of its builder.
KINDS: dict[str, str] = {
    "rotor": "fmus.native.rotor:build_native_rotor",
    "support": "fmus.native.support:build_native_support",
    "amplifier": "fmus.native.amplifier:build_native_amplifier",
    "controller": "fmus.native.controller:build_native_controller",
}


def builder(kind: str) -> Callable[..., Path]:
    """The builder function of native ``kind`` (KeyError naming the known kinds if there is none)."""
    if kind not in KINDS:
        raise KeyError(f"no native FMU kind {kind!r}; native kinds: {', '.join(sorted(KINDS))}")
    module, func = KINDS[kind].split(":")
    return getattr(importlib.import_module(module), func)


def build_native_fmu(kind: str, out_dir, *, name: str | None = None, **model_inputs) -> Path:
    """Build the native FMU of ``kind`` into ``out_dir`` (see :data:`KINDS`); return the ``.fmu`` path."""
    return builder(kind)(out_dir, name=name, **model_inputs)
