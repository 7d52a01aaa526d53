"""The damper design study: Pareto filter exact, objectives consistent with the direct model."""

import json
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from fmus.support.damper_design import apply_design, objectives
from fmus.support.material import load_material
from fmus.support.pmb_rotor import load_system, load_unbalances
from orchestrator.cli import main
from orchestrator.studies.damper_design import run_study
from orchestrator.studies.pareto import pareto_mask

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "pmb_viscoelastic"
SYSTEM = str(EXAMPLE / "system.toml")


def test_pareto_mask_equals_brute_force_definition():
    rng = np.random.default_rng(0)
    F = rng.random((300, 2))
    F[5] = F[6]  # a duplicate: neither dominates the other
    mask = pareto_mask(F)
    for i in range(len(F)):
        dominated = any(np.all(F[j] <= F[i]) and np.any(F[j] < F[i]) for j in range(len(F)) if j != i)
        assert mask[i] == (not dominated)


def test_study_objectives_equal_direct_evaluation_of_the_chosen_design(capsys):
    study = run_study(SYSTEM, samples=4, scheduler="serial", progress=False, speeds=21)
    assert len(study.designs) == 4 * 4  # 4 Sobol points x 2 x 2 material pairs
    d = study.designs[study.chosen]
    mats = {n: load_material(EXAMPLE / "materials" / f"{n}.toml")
            for n in ("butyl_shore_a40", "elastomer_shore_a20")}
    direct = objectives(apply_design(load_system(SYSTEM), d, mats), load_unbalances(SYSTEM),
                        np.linspace(10000, 30000, 21))
    assert_allclose(study.objectives[study.chosen], direct, rtol=1e-10)
    assert study.pareto[study.chosen]  # the minimax design is never dominated
    assert study.objectives[study.chosen].max() == study.objectives.max(axis=1).min()


def test_cli_reports_the_seed_design_beside_the_chosen_one(tmp_path, capsys):
    rc = main(["optimize-dampers", SYSTEM, "--samples", "2", "--scheduler", "serial", "--out", str(tmp_path),
               "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert (tmp_path / "pareto.png").is_file()
    # The seed's Table 3 design is what examples/pmb_viscoelastic/system.toml holds.
    assert 50e-6 < out["seed_table_3_design"]["max_relative_deflection_m"] < 500e-6
    assert out["pareto_front"]
