"""The ``fe_updating`` seed-reproduction runner (rows of docs/VALIDATION.md) on the fastest seed case."""

from pathlib import Path

import pytest

from orchestrator.reproduce import reproduce

ROOT = Path(__file__).resolve().parents[2]


def test_soni_rows_report_the_build_the_effects_and_the_chi_square():
    rows = {r["quantity"]: r for r in reproduce(ROOT / "examples/ship_rotor", only=["fe_updating"]).rows}
    before = next(r for q, r in rows.items() if q.endswith("untouched build"))
    assert before["deviation_pct"] == pytest.approx(-5.9, abs=0.1)  # 14.90 Hz at 950 rpm vs 15.83
    effects = next(r for q, r in rows.items() if "effects found" in q)
    assert effects["model"] == "none" and "no effect found" in effects["note"]
    chi2 = [r["model"] for q, r in rows.items() if "chi-square" in q]
    assert chi2[0] == pytest.approx(((14.90 / 15.833 - 1) / 0.02) ** 2, rel=0.02) and chi2[1] == chi2[0]
