"""Seed-reproduction runners, referenced by name from an example's ``reproduce.toml``.

A runner is a function ``fn(example_dir: Path, **args) -> dict`` returning plain values (numbers, lists,
nested dicts). Register it with :func:`runner`; every module in this package is imported on first lookup,
so adding a runner needs no edit elsewhere.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable

RUNNERS: dict[str, Callable[..., dict]] = {}
_loaded = False


def runner(name: str):
    """Decorator registering ``fn`` as the runner called ``name``."""

    def decorate(fn):
        if name in RUNNERS and RUNNERS[name] is not fn:
            raise RuntimeError(f"runner {name!r} registered twice")
        RUNNERS[name] = fn
        return fn

    return decorate


def get_runner(name: str) -> Callable[..., dict]:
    """Return the runner called ``name``; ``KeyError`` if there is none."""
    global _loaded
    if not _loaded:
        for info in pkgutil.iter_modules(__path__):
            importlib.import_module(f"{__name__}.{info.name}")
        _loaded = True
    return RUNNERS[name]


def available() -> list[str]:
    """Names of every registered runner (importing all runner modules first)."""
    try:
        get_runner("")
    except KeyError:
        pass
    return sorted(RUNNERS)
