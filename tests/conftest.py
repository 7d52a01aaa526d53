"""Session fixtures shared by the test folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

# First, before any test module imports numpy: orchestrator sets one BLAS thread (orchestrator/__init__.py),
# which works only before numpy's OpenBLAS starts. Imported later (after `import numpy` in a test helper),
# numpy's BLAS keeps 2 threads, and on a loaded 2-core machine a 61x61 complex matmul then takes ~70 ms
# instead of ~0.1 ms.
import orchestrator  # noqa: F401, E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def built_examples(tmp_path_factory) -> Path:
    """A copy of ``examples/`` with every FMU its systems reference built into their ``resources/``.

    Built once per session from the working tree with pythonfmu (``rotorcosim build-fmus --python``), so
    tests never depend on what a developer built by hand.
    """
    from fmus.build import build_all
    from orchestrator.examples import install_fmus

    build = tmp_path_factory.mktemp("fmus")
    build_all(build)
    examples = tmp_path_factory.mktemp("examples") / "examples"
    shutil.copytree(ROOT / "examples", examples, ignore=shutil.ignore_patterns("resources", "*.fmu"))
    install_fmus(build, examples)
    return examples


@pytest.fixture(scope="session")
def native_examples(tmp_path_factory) -> Path:
    """A copy of ``examples/`` with native FMUs where they exist, as ``rotorcosim build-fmus`` installs them."""
    from fmus.build import build_all
    from orchestrator.examples import install_fmus

    build = tmp_path_factory.mktemp("native_fmus")
    build_all(build, native=True)
    examples = tmp_path_factory.mktemp("native_examples") / "examples"
    shutil.copytree(ROOT / "examples", examples, ignore=shutil.ignore_patterns("resources", "*.fmu"))
    install_fmus(build, examples, native=True)
    return examples
