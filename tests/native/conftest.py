"""Native FMUs and their pythonfmu twins, built once per session (binaries cached by fmus/native/compile.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))  # the twin.py helpers


@pytest.fixture(scope="session")
def native_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("native")


@pytest.fixture(scope="session")
def twin_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("twin")


@pytest.fixture(scope="session")
def native_rotor(native_dir) -> Path:
    """The HMBTR rotor (examples/hmbtr/rotor.toml) as a native FMU for every platform."""
    from fmus.native.rotor import build_native_rotor

    return build_native_rotor(native_dir, rotor_definition=ROOT / "examples/hmbtr/rotor.toml", name="hmbtr_rotor")


@pytest.fixture(scope="session")
def twin_rotor(twin_dir) -> Path:
    from fmus.build import build_fmu

    return build_fmu("rotor", twin_dir, rotor_definition=ROOT / "examples/hmbtr/rotor.toml", name="hmbtr_rotor")


@pytest.fixture(scope="session")
def native_support(native_dir) -> Path:
    from fmus.native.support import build_native_support

    return build_native_support(native_dir, platforms=("linux64",))


@pytest.fixture(scope="session")
def twin_support(twin_dir) -> Path:
    from fmus.build import build_fmu

    return build_fmu("support", twin_dir)
