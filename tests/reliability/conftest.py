"""Fixtures of the reliability suite: a hostile pythonfmu FMU built once per session, and a system using it.

The system (:data:`_hostile.SSD`) has two instances of ``Hostile.fmu``: ``ramp`` (well behaved) and
``hostile`` (whose ``mode`` and ``fail_time`` the tests set with ``--param``), each wired to a system output,
so an error has to name the right instance of the same FMU. Step 0.01 s, stop time 1 s.
"""

from __future__ import annotations

import json
from pathlib import Path

import _hostile
import pytest


@pytest.fixture(scope="session")
def hostile_fmu(tmp_path_factory) -> Path:
    """The built ``Hostile.fmu``."""
    from pythonfmu import FmuBuilder

    out = tmp_path_factory.mktemp("hostile_fmu")
    return Path(FmuBuilder.build_FMU(_hostile.SOURCES / "Hostile.py", dest=out))


@pytest.fixture
def hostile_system(tmp_path, hostile_fmu) -> Path:
    """A fresh copy of the hostile system (its own folder, so tests can edit it)."""
    return _hostile.write_system(tmp_path / "system", hostile_fmu)


def pytest_sessionfinish(session, exitstatus):
    if _hostile.CASES and _hostile.SUMMARY:
        Path(_hostile.SUMMARY).write_text(
            json.dumps(sorted(_hostile.CASES, key=lambda c: (c["category"], c["case"])), indent=1) + "\n",
            encoding="utf-8",
        )
