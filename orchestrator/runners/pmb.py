"""Seed-reproduction runners of the PMB rotor on viscoelastic rings (seed 000): ``pmb_modes``, ``pmb_runup``.

Both read ``system`` (a ``system.toml`` relative to the example folder, see
:func:`fmus.support.pmb_rotor.load_system`) with one of its ``parameter_set`` tables.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmus.support.pmb_rotor import load_system, load_unbalances, modes, peak_response, unbalance_response
from orchestrator.runners import runner


@runner("pmb_modes")
def run_modes(example_dir: Path, *, system: str, parameter_set: str = "design", speed_rpm: float = 0.0) -> dict:
    """Forward modes at ``speed_rpm``: ``frequencies_hz``, ``damping_pct``, ``descriptions`` (what moves),
    and named ones: ``rigid_hz`` (the modes with < 20 % of kinetic energy in shaft bending, lowest first) and
    ``bending_hz`` (the rest)."""
    res = modes(load_system(Path(example_dir) / system, parameter_set=parameter_set), speed_rpm)
    fw = res.forward()
    flex = res.energy_share[fw, 2]
    f, zeta = res.frequency_hz[fw], res.damping_ratio[fw]
    return {
        "speed_rpm": float(speed_rpm),
        "frequencies_hz": f.tolist(),
        "damping_pct": (100 * zeta).tolist(),
        "descriptions": [res.descriptions[i] for i in fw],
        "bending_energy_share": flex.tolist(),
        "rigid_hz": f[flex < 0.2].tolist(),
        "rigid_damping_pct": (100 * zeta[flex < 0.2]).tolist(),
        "bending_hz": f[flex >= 0.2].tolist(),
        "bending_damping_pct": (100 * zeta[flex >= 0.2]).tolist(),
    }


@runner("pmb_runup")
def run_runup(
    example_dir: Path,
    *,
    system: str,
    parameter_set: str = "design",
    speeds_rpm=(300.0, 30000.0, 991),
    operating_rpm=(10000.0, 30000.0),
) -> dict:
    """Unbalance run-up over ``speeds_rpm = [start, stop, count]`` for each unbalance case of the set.

    Returns, in micrometres: ``max_relative_um`` over the whole run-up (every case and PMB plane; the
    resonance peak refined between grid points, :func:`~fmus.support.pmb_rotor.peak_response`),
    ``max_relative_operating_um`` inside ``operating_rpm``, ``max_absolute_rotor_um`` (rotor orbit in the
    PMB planes, what the seed's laser sensors measured), per case ``cases.{name}.{...}`` with the speed and
    plane of each maximum.
    """
    path = Path(example_dir) / system
    sysm = load_system(path, parameter_set=parameter_set)
    a, b, n = speeds_rpm
    # the operating limits are grid points, so the operating maximum does not depend on the grid
    speeds = np.union1d(np.linspace(a, b, int(n)), [x for x in operating_rpm if a <= x <= b])
    op = (speeds >= operating_rpm[0]) & (speeds <= operating_rpm[1])
    cases = {}
    for unb in load_unbalances(path, parameter_set=parameter_set):
        res = unbalance_response(sysm, speeds, unbalance=unb)
        peak, plane, at = peak_response(sysm, res)  # refined between grid points
        op_peak = max((float(v[op].max()), k, float(speeds[op][v[op].argmax()])) for k, v in res.relative.items())
        ab_peak, ab_plane, ab_at = peak_response(sysm, res, absolute=True)
        cases[unb.name] = {
            "max_relative_um": 1e6 * peak,
            "plane": plane,
            "speed_rpm": at,
            "max_relative_operating_um": 1e6 * op_peak[0],
            "operating_plane": op_peak[1],
            "operating_speed_rpm": op_peak[2],
            "max_absolute_rotor_um": 1e6 * ab_peak,
            "absolute_plane": ab_plane,
            "absolute_speed_rpm": ab_at,
        }
    worst = max(cases.values(), key=lambda c: c["max_relative_um"])
    worst_op = max(cases.values(), key=lambda c: c["max_relative_operating_um"])
    worst_ab = max(cases.values(), key=lambda c: c["max_absolute_rotor_um"])
    name = {id(v): k for k, v in cases.items()}
    return {
        "max_relative_um": worst["max_relative_um"],
        "max_relative_operating_um": worst_op["max_relative_operating_um"],
        "max_absolute_rotor_um": worst_ab["max_absolute_rotor_um"],
        "air_gap_um": 500.0,
        "cases": cases,
        "notes": {
            "max_relative_um": f"worst case {name[id(worst)]!r}, {worst['plane']} at {worst['speed_rpm']:.0f} rpm",
            "max_relative_operating_um": f"worst case {name[id(worst_op)]!r}, {worst_op['operating_plane']} at "
            f"{worst_op['operating_speed_rpm']:.0f} rpm",
            "max_absolute_rotor_um": f"worst case {name[id(worst_ab)]!r}, {worst_ab['absolute_plane']} at "
            f"{worst_ab['absolute_speed_rpm']:.0f} rpm",
        },
    }
