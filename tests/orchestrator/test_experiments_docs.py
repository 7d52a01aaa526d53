"""The experiment examples in docs/experiments.md are valid experiment files."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from orchestrator.experiments import KINDS, parse_experiment, plan

DOC = Path(__file__).resolve().parents[2] / "docs" / "experiments.md"
BLOCKS = [b for b in re.findall(r"```toml\n(.*?)```", DOC.read_text(), flags=re.S) if "[experiment]" in b]


def test_the_documentation_shows_an_example_of_every_kind():
    kinds = {re.search(r'kind = "(\w+)"', b).group(1) for b in BLOCKS}
    assert kinds == set(KINDS)


@pytest.mark.parametrize("block", BLOCKS, ids=lambda b: re.search(r'kind = "(\w+)"', b).group(1))
def test_documented_example_parses_and_plans(block):
    exp = parse_experiment(block, file="docs/experiments.md")
    runs = plan(exp, step_size=exp.step_size or 2e-4)
    assert runs and all(r.n_steps > 0 for r in runs)
