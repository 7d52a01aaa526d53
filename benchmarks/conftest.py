"""Fixtures of the benchmarks: the HMBTR example with freshly built FMUs.

The FMUs are built from the working tree once per session (as ``rotorcosim build-fmus`` does), so a
figure always belongs to the code it is printed next to, never to FMUs a developer built earlier.
Run with ``.venv/bin/python -m pytest benchmarks --benchmark-enable``; each benchmark also prints its
figures and stores them in ``benchmark.extra_info`` (``--benchmark-json FILE`` keeps them). BLAS runs
with one thread unless the environment says otherwise (set when ``fmus``/``orchestrator`` are imported).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

# Before any benchmark imports numpy: orchestrator limits BLAS to one thread, which works only before
# numpy's OpenBLAS starts (tests/conftest.py does the same).
import orchestrator  # noqa: F401, E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def hmbtr(tmp_path_factory) -> Path:
    """A copy of ``examples/hmbtr`` with its three FMUs (rotor, amplifier, controller) built and installed."""
    from fmus.build import build_fmu
    from orchestrator.examples import install_fmus

    build = tmp_path_factory.mktemp("fmus")
    for kind in ("amplifier", "controller"):
        build_fmu(kind, build)
    examples = tmp_path_factory.mktemp("examples")
    shutil.copytree(
        ROOT / "examples" / "hmbtr", examples / "hmbtr", ignore=shutil.ignore_patterns("resources", "*.fmu")
    )
    install_fmus(build, examples)  # builds hmbtr_rotor.fmu from rotor.toml
    return examples / "hmbtr"


@pytest.fixture(scope="session")
def ship_rotor(tmp_path_factory) -> Path:
    """A copy of ``examples/ship_rotor`` with its rotor, amplifier and controller FMUs built and installed."""
    from fmus.build import build_fmu
    from orchestrator.examples import install_fmus

    build = tmp_path_factory.mktemp("fmus_ship")
    for kind in ("amplifier", "controller", "ship"):
        build_fmu(kind, build)
    examples = tmp_path_factory.mktemp("examples_ship")
    shutil.copytree(ROOT / "examples" / "ship_rotor", examples / "ship_rotor",
                    ignore=shutil.ignore_patterns("resources", "*.fmu"))
    install_fmus(build, examples)
    return examples / "ship_rotor"


@pytest.fixture(scope="session")
def hmbtr_native(hmbtr, tmp_path_factory) -> Path:
    """The same HMBTR copy with its FMUs rebuilt as native (C) FMUs (``orchestrator.bench.native_variant``)."""
    from orchestrator.bench import native_variant

    return native_variant(hmbtr, tmp_path_factory.mktemp("native"))
