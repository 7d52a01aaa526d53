"""Native amplifier-actuator FMU: equals its pythonfmu twin, the closed-form current loop and force law,
and refuses bad parameters with an error naming them.

The twin comparison uses the same random inputs on both FMUs through FMPy (300 steps, 4 axes), with the
displacement changed again after each step before the outputs are read (the force has direct
feedthrough of ``x``; so has ``F_mean``, the force averaged over the step at the present ``x``). Every case
compares ``F_mean`` too (exponential and RK4 branches, both laws). Tolerance 1e-12 relative to the largest
value of each output: both runtimes do the same floating-point operations in the same order, so only
libm/BLAS round-off may differ.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from test_host import host  # noqa: F401 - H1's C host fixture (fmus/native/c/host.c)
from twin import Driven, exit_init_log

from fmus.amplifier import AmplifierParameters
from fmus.amplifier.actuator import coil_inductance
from fmus.build import build_fmu
from fmus.native.amplifier import build_native_amplifier

N_AXES = 4
H = 2e-4  # s, the HMBTR communication step
QUANTITIES = ("F", "F_mean", "i_c", "i_1", "i_2")
OUTPUTS = [f"axis_{k}.{q}" for k in range(1, N_AXES + 1) for q in QUANTITIES]


def col(q: str, axis: int = 1) -> int:
    """Column of output ``axis_<axis>.<q>`` in the rows of :func:`drive`."""
    return OUTPUTS.index(f"axis_{axis}.{q}")


def cols(q: str) -> slice:
    """Columns of ``q`` for the 4 axes."""
    return slice(col(q), None, len(QUANTITIES))


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("amp")
    return {
        "native": build_native_amplifier(out / "native", platforms=("linux64",)),
        "python": build_fmu("amplifier", out / "python"),
    }


def _inputs(rng, n, u_max=4.0):
    u = rng.uniform(-u_max, u_max, (n, N_AXES))  # V: k_a u beyond the 0.5 A bias (current limits hit)
    x = rng.uniform(-2e-4, 2e-4, (n, N_AXES))  # m, within the 0.76 mm gap
    x_after = rng.uniform(-2e-4, 2e-4, (n, N_AXES))  # set after each step, before the outputs are read
    return u, x, x_after


def drive(fmu, params, u, x, x_after, *, h=H):
    """Outputs (n + 1, 20): at the start, then after each step (with ``x_after`` set)."""
    d = Driven(fmu, "amplifier")
    try:
        d.initialize(params)
        rows = [d.get(OUTPUTS)]
        for k in range(len(u)):
            d.set({f"axis_{j + 1}.u": u[k, j] for j in range(N_AXES)}
                  | {f"axis_{j + 1}.x": x[k, j] for j in range(N_AXES)})
            d.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            d.set({f"axis_{j + 1}.x": x_after[k, j] for j in range(N_AXES)})
            rows.append(d.get(OUTPUTS))
        return np.array(rows)
    finally:
        d.close()


def _saturated_fraction(p: AmplifierParameters, rows, u, h=H) -> float:
    """Fraction of coil steps where the supply voltage limits the slew (the RK4 branch), from the twin's
    recorded currents and the commands of the inputs (CurrentLoop's criterion, written out)."""
    omega = 2 * math.pi * p.bandwidth_hz
    L = coil_inductance(p)
    i1, i2 = rows[:-1, cols("i_1")], rows[:-1, cols("i_2")]
    ic = p.amplifier_gain * u
    t1 = np.clip(p.bias_current + ic, p.coil_current_min, p.coil_current_max)
    t2 = np.clip(p.bias_current - ic, p.coil_current_min, p.coil_current_max)
    sat = [omega * abs(i - t) + p.coil_resistance / L * np.maximum(abs(i), abs(t)) > p.supply_voltage / L
           for i, t in ((i1, t1), (i2, t2))]
    return float(np.mean(np.concatenate(sat)))


# name: (parameters, input amplitude [V], admitted range of the voltage-limited fraction of coil steps)
CASES = {
    "nonlinear": ({}, 1.0, (0.0, 0.0)),
    "nonlinear_large": ({}, 4.0, (0.02, 0.5)),
    "voltage_limited": ({"supply_voltage": 5.0, "coil_resistance": 2.0}, 4.0, (0.2, 1.0)),
    "linear_overrides": ({"force_law": "linear", "current_gain": 3.0, "position_stiffness": -2000.0,
                          "coil_inductance": 0.02, "derating": 0.9, "pole_angle": 0.3,
                          "coil_current_min": -3.75}, 4.0, (0.2, 1.0)),
    "linear_theory": ({"force_law": "linear", "bias_current": 0.8, "iron_path_length": 0.05}, 4.0, (0.0, 1.0)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_native_equals_pythonfmu_twin(fmus, case):
    params, u_max, (sat_lo, sat_hi) = CASES[case]
    u, x, x_after = _inputs(np.random.default_rng(11), 300, u_max)
    native = drive(fmus["native"], params, u, x, x_after)
    python = drive(fmus["python"], params, u, x, x_after)
    # the case exercises the branch it is named for (exact exponential only, or RK4 sub-steps)
    frac = _saturated_fraction(AmplifierParameters.from_fmu_parameters(params), python, u)
    assert sat_lo <= frac <= sat_hi
    if sat_hi == 0.0:
        assert frac == 0.0
    scale = np.max(np.abs(python), axis=0)
    assert np.all(scale > 0)
    # F_mean is the step's average, not the end-of-step force (a twin that copied F would fail here)
    f_scale = np.max(np.abs(python[:, cols("F")]))
    assert np.max(np.abs(python[1:, cols("F_mean")] - python[1:, cols("F")])) > 0.05 * f_scale
    assert_allclose(native, python, rtol=0, atol=1e-12 * scale.max())
    err = np.max(np.abs(native - python), axis=0) / scale
    assert err.max() <= 1e-12, f"{OUTPUTS[int(err.argmax())]}: {err.max():.2e}"


def test_step_response_and_force_law_closed_form(fmus):
    """Unsaturated step of u: i_c = k_a u (1 - exp(-omega t)); push-pull force of eq. 17 at that current,
    computed here from the thesis formula (independent of fmus.amplifier); F_mean: eq. 17 with i^2 replaced
    by its exact average over each step (i = a + b e^{-omega t} integrated in closed form)."""
    p = AmplifierParameters()
    u0, x0, n = 0.5, 1e-4, 40
    u = np.full((n, N_AXES), u0)
    x = np.full((n, N_AXES), x0)
    rows = drive(fmus["native"], {}, u, x, x)
    t = H * np.arange(n + 1)
    omega = 2 * math.pi * p.bandwidth_hz
    ic = p.amplifier_gain * u0 * (1 - np.exp(-omega * t))
    assert_allclose(rows[:, col("i_c")], ic, rtol=1e-12, atol=1e-15)
    i1, i2 = p.bias_current + ic, p.bias_current - ic
    mu0 = 4e-7 * math.pi
    c = p.derating * mu0 * p.turns**2 * p.pole_area
    lfe = p.iron_path_length / p.relative_permeability
    d1, d2 = (2 * (p.air_gap - x0) + lfe) ** 2, (2 * (p.air_gap + x0) + lfe) ** 2
    force = c * i1**2 / d1 - c * i2**2 / d2
    assert_allclose(rows[1:, col("F")], force[1:], rtol=1e-12)
    assert_allclose(rows[1:, col("i_1")], i1[1:], rtol=1e-12)

    def mean_sq(a, b):  # average of (a + b e^{-omega s})^2 over [t_n, t_n + H], n = 0..n-1
        e1 = (np.exp(-omega * t[:-1]) - np.exp(-omega * t[1:])) / (omega * H)
        e2 = (np.exp(-2 * omega * t[:-1]) - np.exp(-2 * omega * t[1:])) / (2 * omega * H)
        return a * a + 2 * a * b * e1 + b * b * e2

    ka_u = p.amplifier_gain * u0
    f_mean = c * mean_sq(p.bias_current + ka_u, -ka_u) / d1 - c * mean_sq(p.bias_current - ka_u, ka_u) / d2
    assert_allclose(rows[1:, col("F_mean")], f_mean, rtol=1e-12)
    # while the current still moves (first 4 steps) the mean differs from the end-of-step force
    assert np.all(np.abs(rows[1:5, col("F_mean")] - rows[1:5, col("F")]) > 1e-3 * np.abs(force[1:5]))
    assert rows[0, col("F_mean")] == rows[0, col("F")]  # before the first step



@pytest.mark.parametrize(
    ("params", "named"),
    [
        ({"air_gap": float("nan")}, "air_gap: must be a finite number"),
        ({"bandwidth_hz": 0.0}, "bandwidth_hz: must be > 0"),
        ({"bias_current": 5.0}, "bias_current:"),
        ({"position_stiffness": 10.0}, "position_stiffness:"),
        ({"force_law": "quadratic"}, "force_law:"),
    ],
)
def test_bad_parameter_is_an_error_naming_it(fmus, capfd, params, named):
    log = exit_init_log(fmus["native"], params, capfd, "amplifier")
    assert named in log
    assert len([line for line in log.splitlines() if named in line]) == 1


def test_reset_and_second_instance_repeat_the_run(fmus):
    u, x, x_after = _inputs(np.random.default_rng(5), 50)
    first = drive(fmus["native"], {"supply_voltage": 5.0}, u, x, x_after)
    d = Driven(fmus["native"], "amplifier")
    other = Driven(fmus["native"], "amplifier_2")  # a second instance in the same process
    try:
        for inst in (d, other):
            inst.initialize({"supply_voltage": 5.0})
        for k in range(20):  # disturb the first instance, then reset it
            d.set({"axis_1.u": 3.0})
            d.fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        d.fmu.reset()
        d.initialize({"supply_voltage": 5.0})
        rows = {id(d): [d.get(OUTPUTS)], id(other): [other.get(OUTPUTS)]}
        for k in range(len(u)):
            for inst in (d, other):
                inst.set({f"axis_{j + 1}.u": u[k, j] for j in range(N_AXES)}
                         | {f"axis_{j + 1}.x": x[k, j] for j in range(N_AXES)})
                inst.fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
                inst.set({f"axis_{j + 1}.x": x_after[k, j] for j in range(N_AXES)})
                rows[id(inst)].append(inst.get(OUTPUTS))
    finally:
        other.close()
        d.close()
    assert np.array_equal(np.array(rows[id(d)]), first)
    assert np.array_equal(np.array(rows[id(other)]), first)


@pytest.mark.parametrize("kind", ["amplifier", "controller"])
def test_windows_and_macos_binaries_export_only_fmi2(kind, tmp_path):
    """The cross-compiled binaries of H2's kinds: a PE32+ x86_64 DLL and a universal x86_64/arm64 dylib,
    exporting exactly the FMI 2.0 co-simulation functions (the kind's callbacks stay hidden)."""
    import struct

    import pefile
    from macholib.mach_o import CPU_TYPE_NAMES
    from macholib.MachO import MachO
    from macholib.SymbolTable import SymbolTable
    from test_package import FMI2_CS

    from fmus.native import compile as cc

    binaries = cc.compile_kind(kind, ("win64", "darwin64"))
    pe = pefile.PE(data=binaries["win64"])
    assert pe.FILE_HEADER.Machine == pefile.MACHINE_TYPE["IMAGE_FILE_MACHINE_AMD64"] and pe.is_dll()
    assert {e.name.decode() for e in pe.DIRECTORY_ENTRY_EXPORT.symbols} == FMI2_CS
    data = binaries["darwin64"]
    assert struct.unpack_from(">I", data)[0] == 0xCAFEBABE  # fat Mach-O
    path = tmp_path / "lib.dylib"
    path.write_bytes(data)
    macho = MachO(str(path))
    assert sorted(CPU_TYPE_NAMES[h.header.cputype] for h in macho.headers) == ["ARM64", "x86_64"]
    for header in macho.headers:
        exported = {name.decode()[1:] for _, name in SymbolTable(macho, header).extdefsyms}
        assert {n for n in exported if not n.startswith("_")} == FMI2_CS


def test_outputs_in_initialization_mode_equal_the_twins(fmus):
    """Before exitInitializationMode (a master's initial propagation) both FMUs answer the bias currents and
    the force at the displacement set so far."""
    got = {}
    for label, fmu in fmus.items():
        d = Driven(fmu, "amplifier")
        try:
            d.fmu.setupExperiment(startTime=0.0)
            d.fmu.enterInitializationMode()
            d.set({"bias_current": 0.7, "axis_1.x": 1e-4, "axis_3.x": -2e-4})
            got[label] = d.get(OUTPUTS)
        finally:
            d.close()
    assert abs(got["python"][col("F")]) > 0.1 and got["python"][col("i_1")] == 0.7  # negative stiffness; i_b
    for label in got:  # no step taken: the mean force is the force
        assert np.array_equal(got[label][cols("F_mean")], got[label][cols("F")])
    assert_allclose(got["native"], got["python"], rtol=1e-14, atol=0)


def test_runs_in_a_c_host_with_an_empty_environment(host, fmus, tmp_path):  # noqa: F811 - the fixture
    """H1's C host (no Python in the process, ``env -i``; ``-n``: nonlinear model), 20 of 20 runs:
    re-instantiation, two instances at once and reset reproduce the first run; the outputs equal FMPy's.
    Input axis_1.u = 10 sin(0.05 k) V: current limits and the voltage-limited slew are both hit."""
    from twin import host_args, host_runs_agree, run

    fmu = fmus["native"]
    n = 300
    result = host_runs_agree(host_args(host, fmu, tmp_path / "my fmu", input_name="axis_1.u", outputs=OUTPUTS,
                                       n_steps=n, h=H, nonlinear=True))
    ref = run(fmu, [{"axis_1.u": 10.0 * np.sin(0.05 * k)} for k in range(n)], OUTPUTS, h=H)[-1]
    assert abs(ref[col("i_c")]) > 0.5  # axis_1.i_c follows the command
    np.testing.assert_array_equal(result, ref)
