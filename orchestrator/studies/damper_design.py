"""The PMB rotor's damper design study (seed 000, Table 2): a Pareto search distributed through Dask.

Designs are a scrambled Sobol sample (scipy.stats.qmc) of the Table 2 box — heights 5-20 mm, upper ring
-30..-50 mm, lower ring -50..-100 mm — crossed with every material pair; each is evaluated on both unbalance
cases (two objectives: the maximum relative deflection with the unbalance at the top and at the bottom) by
:mod:`fmus.support.damper_design`. The chosen design minimizes the worse of the two (minimax), which is the
seed's single objective "minimize the maximum relative deflection for both unbalance positions".
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from fmus.support.damper_design import TABLE_2_BOUNDS, DamperDesign, apply_design, objectives
from orchestrator.studies.pareto import pareto_mask
from orchestrator.sweep import map_points


@dataclass(frozen=True)
class DamperStudy:
    """Designs, their objectives [m] (n, 2), the Pareto mask and the minimax choice."""

    designs: tuple[DamperDesign, ...]
    objectives: np.ndarray
    pareto: np.ndarray
    chosen: int
    unbalances: tuple[str, ...]
    speed_range_rpm: tuple[float, float]


def sample_designs(n: int, materials: list[str], *, seed: int = 0) -> list[DamperDesign]:
    """``n`` Sobol points of the Table 2 box (rounded up to a power of two) for every material pair."""
    keys = list(TABLE_2_BOUNDS)
    lo = np.array([TABLE_2_BOUNDS[k][0] for k in keys])
    hi = np.array([TABLE_2_BOUNDS[k][1] for k in keys])
    m = int(np.ceil(np.log2(max(n, 2))))
    pts = qmc.scale(qmc.Sobol(len(keys), scramble=True, seed=seed).random_base2(m), lo, hi)
    return [DamperDesign(*p, mu, ml) for mu, ml in itertools.product(materials, repeat=2) for p in pts]


def _evaluate_chunk(job):
    system_file, parameter_set, designs, speeds = job
    from fmus.support.material import load_material
    from fmus.support.pmb_rotor import load_system, load_unbalances

    system = load_system(system_file, parameter_set=parameter_set)
    unbalances = load_unbalances(system_file, parameter_set=parameter_set)
    materials = _materials(system_file, load_material)
    return [objectives(apply_design(system, d, materials), unbalances, speeds) for d in designs]


def _materials(system_file, load_material) -> dict:
    folder = Path(system_file).parent / "materials"
    return {p.stem: load_material(p) for p in sorted(folder.glob("*.toml"))}


def run_study(system_file, *, samples: int = 64, parameter_set: str = "design", speed_min_rpm: float = 10000,
              speed_max_rpm: float = 30000, speeds: int = 41, seed: int = 0, scheduler=None,
              progress: bool = True, chunk: int = 16) -> DamperStudy:
    """Sample, evaluate (Dask), and rank damper designs of the system in ``system_file`` (system.toml)."""
    from fmus.support.material import load_material
    from fmus.support.pmb_rotor import load_unbalances

    names = list(_materials(system_file, load_material))
    designs = sample_designs(samples, names, seed=seed)
    rpm = np.linspace(speed_min_rpm, speed_max_rpm, speeds)
    jobs = [(str(system_file), parameter_set, designs[i:i + chunk], rpm) for i in range(0, len(designs), chunk)]
    results = map_points(_evaluate_chunk, jobs, scheduler=scheduler, progress=progress)
    F = np.array([obj for part in results for obj in part])
    unb = tuple(u.name for u in load_unbalances(system_file, parameter_set=parameter_set))
    return DamperStudy(tuple(designs), F, pareto_mask(F), int(np.argmin(F.max(axis=1))), unb,
                       (speed_min_rpm, speed_max_rpm))
