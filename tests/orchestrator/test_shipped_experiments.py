"""Every experiment file shipped under examples/ runs to completion with its default options.

On the examples as ``rotorcosim build-fmus`` installs them (native FMUs). Stepped sines run on a reduced
grid that keeps the hard frequencies (the lowest and highest, next to each notch and the lightly damped
closed-loop bending mode); everything else runs as shipped. A point that does not settle, drift, diverge or
decay fails the test through the experiment's own checks.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted(ROOT.glob("examples/*/experiments/*.toml"))
# Hard points of the HMBTR loop: the ends of the band, the 112 Hz notch, the 197 Hz and 479 Hz closed-loop
# modes (docs/validation_notes/hmbtr_timing.md).
HARD_HZ = "[5.0, 111.0, 113.0, 197.0, 479.0, 700.0]"


def _reduced(text: str) -> str:
    return re.sub(r"(?m)^frequencies_hz\s*=.*$", f"frequencies_hz = {HARD_HZ}", text)


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=[f"{p.parent.parent.name}/{p.stem}" for p in SHIPPED])
def test_shipped_experiment_runs_to_completion(path, native_examples, tmp_path):
    from orchestrator.cli import main
    from orchestrator.dataset import read_dataset

    exp = tmp_path / path.name
    exp.write_text(_reduced(path.read_text()))
    example = native_examples / path.parent.parent.name
    out = tmp_path / "dataset"
    code = main(["identify", str(example), "--experiment", str(exp), "--out", str(out), "--no-progress"])
    assert code == 0
    assert read_dataset(out).complete
