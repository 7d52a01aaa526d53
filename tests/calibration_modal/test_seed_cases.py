"""Modal updating on the seeds' FE rotors (docs/validation_notes/fe_updating.md): the untouched builds'
errors against the seed tables, and what the evidence rules conclude from so few numbers."""

from pathlib import Path

import pytest
import tomli_w

from fmus.rotor.definition import _read_toml
from orchestrator.calibration.modal.update import load_inputs, update

ROOT = Path(__file__).resolve().parents[2]
SEEDS = Path(__file__).parent / "seeds"


def free_free(tmp_path, rotor):
    """The rotor file without its supports (the free-free test article)."""
    d = _read_toml(rotor)
    for k in ("bearings", "supports", "rotational_springs", "reduction"):
        d.pop(k, None)
    p = tmp_path / "free_free.toml"
    p.write_text(tomli_w.dumps(d))
    return p


@pytest.mark.slow
def test_hmbtr_free_free_table6_residual_is_not_explained_by_one_effect(tmp_path):
    rf, data = load_inputs(free_free(tmp_path, ROOT / "examples/hmbtr/rotor_fe.toml"),
                           SEEDS / "hmbtr_table6_free_free.toml")
    res = update(rf, data)
    errors = [100 * (p.frequency_hz / m.frequency_hz - 1) for p, m in zip(res.before.paired, data.modes, strict=True)]
    assert errors == pytest.approx([-29.5, -25.8, -31.2], abs=0.1)  # the build's -26..-31 % (issue 14)
    # the best single effect (all stacks at their full section) still leaves mode 2 17 % low: not accepted
    assert res.status == "no effect found" and res.residual_left
    assert any(c == "stack_stiffness" for c, _, _ in res.rejected)


def test_soni_first_critical_speed_one_number_cannot_single_out_an_effect():
    rf, data = load_inputs(ROOT / "examples/ship_rotor/rotor.toml", SEEDS / "soni_first_critical.toml")
    res = update(rf, data)
    p = res.before.paired[0]
    assert p.whirl == "forward"
    assert 100 * (p.frequency_hz / data.modes[0].frequency_hz - 1) == pytest.approx(-5.9, abs=0.1)
    # 1 datum, ~20 one-parameter candidates that each fit it exactly: the Bonferroni test refuses all
    assert res.status == "no effect found" and not res.accepted
