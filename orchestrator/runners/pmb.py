"""Seed-reproduction runners of the PMB rotor on viscoelastic rings (seed 000): ``pmb_modes``, ``pmb_runup``
(frequency domain, :mod:`fmus.support.pmb_rotor`) and ``pmb_cosim_runup`` (the same run-up co-simulated on the
example's SSP system, beside the frequency-domain response).

All read ``system`` (a ``system.toml`` relative to the example folder, see
:func:`fmus.support.pmb_rotor.load_system`) with one of its ``parameter_set`` tables.
"""

from __future__ import annotations

import re
import shutil
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError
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


# ------------------------------------------------------------------------------------------ co-simulation
_SOURCE = re.compile(r'source="resources/([^"/]+)\.fmu"')


def _case_of(exp) -> str:
    """Unbalance case of a run-up experiment: its first force connector ``<case>_Fx``."""
    name = exp.settings.force_inputs[0]
    if not name.endswith("_Fx"):
        raise DefinitionError(exp.source, "runup.force_inputs", f"expected '<unbalance case>_Fx', got {name!r}")
    return name[: -len("_Fx")]


def stage_system(example_dir: Path, ssd: str, system: str, parameter_set: str, out_dir: Path) -> Path:
    """Copy ``ssd`` and the example's ``.ssv`` files to ``out_dir`` with freshly built FMUs in ``resources/``.

    The FMUs the SSD references are built from the working tree: ``support`` (the ring FMU) as it is, any other
    as the rotor FMU of :func:`fmus.support.pmb_structure.load_structure_model` of ``system`` and
    ``parameter_set``. Returns the staged SSD.
    """
    from fmus.build import build_fmu
    from fmus.support.pmb_structure import load_structure_model

    example_dir, out_dir = Path(example_dir), Path(out_dir)
    (out_dir / "resources").mkdir(parents=True, exist_ok=True)
    text = (example_dir / ssd).read_text()
    for name in sorted(set(_SOURCE.findall(text))):
        if name == "support":
            build_fmu("support", out_dir / "resources")
        else:
            model = load_structure_model(example_dir / system, parameter_set=parameter_set)
            build_fmu("rotor", out_dir / "resources", rotor_definition=model, name=name)
    for f in example_dir.glob("*.ssv"):
        shutil.copy2(f, out_dir / f.name)
    target = out_dir / "SystemStructure.ssd"
    target.write_text(text)
    return target


def _run_one(job):
    """Worker: one run-up experiment on the staged system (picklable for Dask)."""
    from fmus.rotor._threads import single_thread_blas
    from orchestrator.experiments.runner import run_experiment
    from orchestrator.master import SystemSimulator

    ssd, exp = job
    t0 = time.perf_counter()
    with single_thread_blas():  # small dense mat-vecs: threads only synchronize (17x slower on 2 cores)
        resp = run_experiment(exp, SystemSimulator(str(ssd), algorithm="gauss_seidel"), scheduler="serial",
                              progress=False)
    return resp, time.perf_counter() - t0


def write_unbalance_dataset(out_dir, cases: dict, planes, *, system: str = "pmb_viscoelastic",
                            description: str = "") -> Path:
    """Write co-simulated run-ups as an ``unbalance_response`` dataset that ``rotorcosim calibrate`` reads.

    Parameters
    ----------
    out_dir : path-like
        Dataset directory (created).
    cases : dict[str, UnbalanceResponse]
        Run-up result per unbalance case (:mod:`orchestrator.experiments.runup`), outputs named
        ``<plane>_x`` (the relative deflection); all on one speed grid.
    planes : iterable of str
        PMB planes to write.

    Returns
    -------
    Path
        ``dataset.toml``; one channel per (case, plane): ``input`` = case, ``output`` = plane, CSV
        ``speed_hz, amplitude_m, phase_deg`` (1X amplitude [m], phase relative to the unbalance force [deg]).
    """
    import tomli_w

    from orchestrator.dataset import write_dataset
    from orchestrator.experiments.runup import UnbalanceResponse

    out_dir = Path(out_dir)
    channels = []
    first = None
    for case, resp in cases.items():
        if first is None:
            first = resp
        elif resp.speed_hz.shape != first.speed_hz.shape or not np.allclose(resp.speed_hz, first.speed_hz):
            raise DefinitionError(out_dir, "cases", f"case {case!r}: speed grid differs from the first case's")
        idx = [resp.outputs.index(f"{p}_x") for p in planes]
        sub = UnbalanceResponse(resp.speed_hz, resp.response[:, idx], tuple(f"{case}__{p}" for p in planes),
                                resp.unbalance_kg_m)
        path = write_dataset(out_dir / "_tmp", sub)
        doc = tomllib.loads(path.read_text())
        for ch, plane in zip(doc["channels"], planes, strict=True):
            target = f"unbalance_{case}_{plane}.csv"
            (out_dir / "_tmp" / ch["file"]).replace(out_dir / target)
            channels.append({"input": case, "output": plane, "file": target, "units": "m"})
        shutil.rmtree(out_dir / "_tmp")
    doc = {
        "experiment": {
            "kind": "unbalance_response",
            "system": system,
            "speed_rpm": 0.0,
            "description": description or "co-simulated unbalance run-ups (relative deflection in the PMB planes)",
            "complete": True,
            "reason": "",
        },
        "channels": channels,
    }
    path = out_dir / "dataset.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


@runner("pmb_cosim_runup")
def run_cosim_runup(
    example_dir: Path,
    *,
    system: str = "system.toml",
    ssd: str = "SystemStructure.ssd",
    parameter_set: str = "design",
    experiments=("experiments/runup_top.toml", "experiments/runup_bottom.toml"),
    operating_rpm=(10000.0, 30000.0),
    ramp_s: float | None = None,
    settle_s: float | None = None,
    points: int | None = None,
    dataset: str | None = None,
    scheduler=None,
) -> dict:
    """Co-simulated unbalance run-ups (SSP: structure FMU + ring FMUs) beside the frequency-domain model.

    Each experiment (a ``runup`` file whose force connectors are ``<case>_Fx, <case>_Fy``) runs on ``ssd``
    staged with freshly built FMUs (:func:`stage_system`), in parallel through Dask; ``ramp_s``, ``settle_s``,
    ``points`` override the files' values. At the speeds the run-up reports, pmb_rotor's steady unbalance
    response of the same case (amount from the experiment, station from ``system``) is evaluated.

    Returns
    -------
    dict
        In micrometres: ``max_relative_operating_um`` (co-simulation, every case and PMB plane, reported speeds
        inside ``operating_rpm``), ``frequency_domain_max_relative_operating_um`` (the same speeds), their
        ``difference_pct``; ``max_deviation_operating_pct`` (largest point-wise amplitude deviation inside the
        operating range); per case ``cases.{name}.{...}``; ``step_size_s``, ``wall_time_s`` (per run); with
        ``dataset`` (a directory relative to the example) the run-ups are written there as an
        ``unbalance_response`` dataset (:func:`write_unbalance_dataset`).
    """
    from dataclasses import replace

    from fmus.support.pmb_rotor import Unbalance, rotor_row, stator_row
    from orchestrator.experiments.definition import load_experiment
    from orchestrator.sweep import map_points

    example_dir = Path(example_dir)
    sysm = load_system(example_dir / system, parameter_set=parameter_set)
    stations = {u.name: u for u in load_unbalances(example_dir / system, parameter_set=parameter_set)}
    exps = []
    for f in experiments:
        exp = load_experiment(example_dir / f)
        over = {k: v for k, v in (("ramp_s", ramp_s), ("settle_s", settle_s), ("points", points)) if v is not None}
        if over:
            exp = replace(exp, settings=replace(exp.settings, **over))
        if _case_of(exp) not in stations:
            raise DefinitionError(example_dir / f, "runup.force_inputs",
                                  f"case {_case_of(exp)!r} is not an unbalance of parameter set {parameter_set!r}")
        exps.append(exp)
    with tempfile.TemporaryDirectory(prefix="rotorcosim_pmb_") as tmp:
        staged = stage_system(example_dir, ssd, system, parameter_set, Path(tmp))
        results = map_points(_run_one, [(staged, e) for e in exps], scheduler=scheduler, progress=False,
                             description="co-simulated run-ups")
    cases, responses = {}, {}
    planes = [p for p, _ in sysm.planes]
    for exp, (resp, wall) in zip(exps, results, strict=True):
        name = _case_of(exp)
        st = stations[name]
        unb = Unbalance(name, exp.settings.unbalance_kg_m, st.z, st.phase)
        rpm = 60.0 * resp.speed_hz
        ref = unbalance_response(sysm, rpm, unbalance=unb)
        op = (rpm >= operating_rpm[0] - 1e-6) & (rpm <= operating_rpm[1] + 1e-6)
        c = {"wall_time_s": wall, "speed_rpm": [float(rpm[0]), float(rpm[-1])]}
        worst = (0.0, "", 0.0, 0.0)
        dev = 0.0
        for p, zp in sysm.planes:
            co = resp.amplitude_m[:, resp.outputs.index(f"{p}_x")]
            fd = np.abs(ref.dofs @ (rotor_row(sysm, zp) - stator_row(sysm, zp)))
            c[p] = {"max_relative_operating_um": 1e6 * float(co[op].max()),
                    "frequency_domain_max_relative_operating_um": 1e6 * float(fd[op].max()),
                    "max_deviation_operating_pct": 100 * float(np.max(np.abs(co[op] / fd[op] - 1)))}
            dev = max(dev, c[p]["max_deviation_operating_pct"])
            if co[op].max() > worst[0]:
                worst = (float(co[op].max()), p, float(rpm[op][co[op].argmax()]), float(fd[op].max()))
        c.update(max_relative_operating_um=1e6 * worst[0], plane=worst[1], speed_rpm_at_max=worst[2],
                 frequency_domain_max_relative_operating_um=1e6 * worst[3], max_deviation_operating_pct=dev)
        cases[name], responses[name] = c, resp
    co_max = max(cases.values(), key=lambda c: c["max_relative_operating_um"])
    fd_max = max(c["frequency_domain_max_relative_operating_um"] for c in cases.values())
    out = {
        "max_relative_operating_um": co_max["max_relative_operating_um"],
        "frequency_domain_max_relative_operating_um": fd_max,
        "difference_pct": 100 * (co_max["max_relative_operating_um"] / fd_max - 1),
        "max_deviation_operating_pct": max(c["max_deviation_operating_pct"] for c in cases.values()),
        "step_size_s": float(exps[0].step_size),
        "wall_time_s": [c["wall_time_s"] for c in cases.values()],
        "cases": cases,
        "notes": {"max_relative_operating_um": f"{co_max['plane']} at {co_max['speed_rpm_at_max']:.0f} rpm, "
                  f"Gauss-Seidel, step {exps[0].step_size:g} s"},
    }
    if dataset:
        out["dataset"] = str(write_unbalance_dataset(example_dir / dataset, responses, planes,
                                                     description=f"co-simulated run-ups, {ssd}"))
    return out
