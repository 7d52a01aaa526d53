"""Native sampled controller FMU: the timing convention, equality with its pythonfmu twin, designs keyed by
law and sample period, sensor_gain applied in C, and bad input.

Two independent checks of the C runtime on the same random inputs (300 steps, 4 channels, excitation on):

- :func:`reference_run` implements the convention straight from its text (docs/fmus.md, controller timing):
  all samples first, each from the inputs of the step whose ``[t, t + h)`` holds its instant, then the
  delayed DAC signal integrated exactly through its cumulative integral. Tolerance 1e-12 of the largest
  output: the cumulative sums lose ~log10(samples) digits against the C's overlap sums (measured
  < 4e-14 here; half a step more delay changes u by 0.2 of its peak).
- the pythonfmu twin (fmus/controller, same convention) through FMPy, to 1e-12 relative.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from test_host import host  # noqa: F401 - H1's C host fixture (fmus/native/c/host.c)
from twin import Driven, exit_init_log

from fmus.build import build_fmu
from fmus.controller import ControllerParameters, controller_channels, controller_discrete_ss
from fmus.controller.converters import quantize
from fmus.native.controller import build_native_controller, collect_laws

ROOT = Path(__file__).resolve().parents[2]
N_CH = 4
TS = 2e-4  # s, the default sample period
OUTPUTS = [f"ch_{k}.{q}" for k in range(1, N_CH + 1) for q in ("u", "v")]
U_COLS = slice(0, None, 2)

MODAL_SSV = ROOT / "examples" / "hmbtr_modal" / "parameters.ssv"
SHIP_SSD = ROOT / "examples" / "ship_rotor" / "SystemStructure.ssd"
SHIP_LAWS = sorted((ROOT / "examples" / "ship_rotor").glob("law_*.ssv"))


#: A law in TOML with no state (a static gain on channels 2 and 4): the n = 0 path of the C code.
TOML_GAIN_LAW = 'kind = "siso"\nchannels = [2, 4]\nblocks = [{type = "gain", k = 0.8}]\n'


def _ssv_law(path: Path) -> str:
    """The controller.law string of an example .ssv (read with the exporter's own collector)."""
    return collect_laws([path])[0][0]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("ctl")
    native = build_native_controller(out / "native", platforms=("linux64",), laws=[(TOML_GAIN_LAW, TS)],
                                     ssp_files=[MODAL_SSV, SHIP_SSD, *SHIP_LAWS])
    return {"native": native, "python": build_fmu("controller", out / "python")}


def _inputs(seed: int, n: int):
    rng = np.random.default_rng(seed)
    y = np.cumsum(rng.normal(0.0, 2e-6, (n, N_CH)), axis=0)  # m: a random walk, sensor volts ~0.1-1 V
    exc = rng.normal(0.0, 0.1, (n, N_CH))  # V, every channel (channels 3, 4 carry only the excitation)
    return y, exc


def drive(fmu, params: dict, h: float, y, exc, *, t0=0.0, name="controller"):
    """Outputs (n + 1, 8) of ``fmu`` (u, v per channel), at the start and after each step."""
    d = Driven(fmu, name)
    try:
        d.initialize(params, start_time=t0)
        rows = [d.get(OUTPUTS)]
        for k in range(len(y)):
            d.set({f"ch_{j + 1}.y": y[k, j] for j in range(N_CH)} | {f"ch_{j + 1}.exc": exc[k, j] for j in range(N_CH)})
            d.fmu.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)
            rows.append(d.get(OUTPUTS))
        return np.array(rows)
    finally:
        d.close()


def reference_run(params: ControllerParameters, h: float, y, exc, *, t0=0.0) -> np.ndarray:
    """Control voltages (n + 1, 4) by the convention's text: 1-2 samples, 3 delayed hold, 4 step average."""
    Ad, Bd, Cd, Dd, Ts = controller_discrete_ss(params)
    idx = np.array(controller_channels(params)) - 1
    eps = 1e-6 * Ts
    ks, q = params.sensor_gain, params.quantization
    x = np.zeros(Ad.shape[0])
    c, k = [], 0
    for step in range(len(y)):  # 1-2: the samples of [t, t + h), from the inputs set before this step
        t = t0 + step * h
        while t0 + k * Ts < t + h - eps:
            assert t0 + k * Ts >= t - eps
            v = ks * y[step, idx]
            if q:
                v = quantize(v, bits=params.adc_bits, full_scale=params.adc_range)
            w = Cd @ x + Dd @ v
            x = Ad @ x + Bd @ v
            ck = exc[step].copy()
            s = w + exc[step, idx]
            ck[idx] = quantize(s, bits=params.dac_bits, full_scale=params.dac_range) if q else s
            c.append(ck)
            k += 1
    c = np.array(c)
    # 3: a(s) = c_j on [t0 + j Ts + D, t0 + (j + 1) Ts + D), 0 before: its integral A(s) is piecewise linear
    D = params.computation_delay * Ts + params.extra_delay
    edges = t0 + D + Ts * np.arange(len(c) + 1)
    cum = np.vstack([np.zeros(N_CH), np.cumsum(c * Ts, axis=0)])
    ends = t0 + h * np.arange(len(y) + 1)
    A = np.column_stack([np.interp(ends, edges, cum[:, ch], left=0.0) for ch in range(N_CH)])
    u = np.zeros((len(y) + 1, N_CH))  # 4: u = 0 before the first step, then the average over each step
    u[1:] = np.diff(A, axis=0) / h
    return u


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


TIMING = list(itertools.product((TS, TS / 4), (0, 1), (0.0, 0.3 * TS), (True, False)))


def _id(case):
    h, cd, extra, q = case
    return f"h=Ts/{round(TS / h)}-cd{cd}-extra{extra / TS:g}Ts-{'q' if q else 'noq'}"


@pytest.mark.parametrize("case", TIMING, ids=_id)
def test_native_follows_the_convention(fmus, case):
    h, cd, extra, q = case
    params = {"computation_delay": cd, "extra_delay": extra, "quantization": q}
    y, exc = _inputs(3, 300)
    got = drive(fmus["native"], params, h, y, exc)
    want = reference_run(ControllerParameters(**params), h, y, exc)
    assert np.max(np.abs(want)) > 1.0  # the law and the excitation are active
    assert _rel(got[:, U_COLS], want) <= 1e-12
    np.testing.assert_array_equal(got[1:, 1::2], 8000.0 * y)  # v = k_s y, the inputs of the last step


@pytest.mark.parametrize("case", TIMING, ids=_id)
def test_native_equals_pythonfmu_twin(fmus, case):
    h, cd, extra, q = case
    params = {"computation_delay": cd, "extra_delay": extra, "quantization": q}
    y, exc = _inputs(4, 300)
    native = drive(fmus["native"], params, h, y, exc)
    python = drive(fmus["python"], params, h, y, exc)
    assert _rel(native, python) <= 1e-12


@pytest.mark.parametrize(
    ("h", "cd", "extra"),
    [(2.5 * TS, 1, 0.7 * TS), (0.3 * TS, 1, 0.7 * TS), (TS / 4, 1, 10 * TS), (3 * TS, 0, 10 * TS)],
    ids=["h=2.5Ts", "h=0.3Ts", "longest-delay", "h=3Ts-longest-delay"],
)
def test_steps_that_do_not_divide_the_period_and_the_longest_delay(fmus, h, cd, extra):
    """Any step size (the FMU allows it) and D up to 11 Ts: still the average of the delayed DAC signal."""
    params = {"computation_delay": cd, "extra_delay": extra, "quantization": False}
    y, exc = _inputs(10, 200)
    got = drive(fmus["native"], params, h, y, exc)
    want = reference_run(ControllerParameters(**params), h, y, exc)
    assert _rel(got[:, U_COLS], want) <= 1e-12


def test_held_dac_value_is_exact_at_a_fraction_of_the_period(fmus):
    """h = Ts/4 and D = Ts (a multiple of h): u over each step is the held DAC value, bit for bit, and
    constant over the four steps of a period; with quantization on it lies on the DAC grid."""
    y, exc = _inputs(5, 200)
    exc[:, 2:] = 0.0
    u = drive(fmus["native"], {"computation_delay": 1}, TS / 4, y, exc)[:, U_COLS]
    held = u[1:].reshape(-1, 4, N_CH)
    assert np.array_equal(held, np.repeat(held[:, :1], 4, axis=1))
    lsb = 20.0 / 2**16
    assert np.array_equal(held[:, 0, :2] / lsb, np.rint(held[:, 0, :2] / lsb))
    assert np.all(held[:1] == 0.0) and np.any(held[1:] != 0.0)  # one period of delay, then the command


def test_start_time_offsets_the_sample_clock(fmus):
    """Samples at t0 + k Ts: a run from t0 = 1.23 s equals the run from 0 (same inputs per step)."""
    y, exc = _inputs(6, 120)
    a = drive(fmus["native"], {"extra_delay": 0.3 * TS}, TS / 4, y, exc, t0=0.0)
    b = drive(fmus["native"], {"extra_delay": 0.3 * TS}, TS / 4, y, exc, t0=1.23)
    assert _rel(b, a) <= 1e-9  # the window ends (t0 + k h) / Ts carry round-off ~ 1e-16 t0 / h


@pytest.mark.parametrize(
    ("law_source", "params"),
    [
        (MODAL_SSV, {"sensor_gain": 8000.0}),
        (MODAL_SSV, {"sensor_gain": 6100.0}),  # modal kx_compensation: D depends on 1/k_s
        (SHIP_LAWS[0], {"sensor_gain": 5000.0, "sample_period": 1e-4, "quantization": False}),  # A/m law
        (SHIP_LAWS[-1], {"sensor_gain": 9000.0, "sample_period": 1e-4, "computation_delay": 1}),
    ],
    ids=["modal", "modal-ks", "ship-A/m-ks", "ship-A/m-ks-cd1"],
)
def test_sensor_gain_dependent_designs_are_applied_in_c(fmus, law_source, params):
    """Laws whose matrices depend on sensor_gain: the native FMU stores them without it and applies it in C;
    the reference designs them with python-control at that sensor_gain."""
    law = _ssv_law(law_source)
    params = {**params, "law": law}
    Ts = params.get("sample_period", TS)
    y, exc = _inputs(7, 200)
    y *= 0.05  # the stiff ship laws saturate the DAC otherwise
    got = drive(fmus["native"], params, Ts / 2, y, exc)
    want = reference_run(ControllerParameters.from_fmu_parameters(params), Ts / 2, y, exc)
    assert _rel(got[:, U_COLS], want) <= 1e-12


def test_static_toml_law_without_states(fmus):
    y, exc = _inputs(11, 100)
    params = {"law": TOML_GAIN_LAW, "extra_delay": 0.3 * TS}
    got = drive(fmus["native"], params, TS / 2, y, exc)
    want = reference_run(ControllerParameters(**params), TS / 2, y, exc)
    assert _rel(got[:, U_COLS], want) <= 1e-12
    exc_only = reference_run(ControllerParameters(**params), TS / 2, 0 * y, exc)
    assert _rel(want[:, 1], exc_only[:, 1]) > 0.1  # the law acts on channel 2 ...
    assert np.array_equal(want[:, 0], exc_only[:, 0])  # ... and not on channel 1


def test_law_spellings_share_one_design(fmus):
    """The canonical JSON of a law found in an .ssv selects the same design as the text itself."""
    law = _ssv_law(MODAL_SSV)
    canonical = json.dumps(json.loads(law), sort_keys=True, separators=(",", ":"))
    assert canonical != law
    y, exc = _inputs(8, 100)
    a = drive(fmus["native"], {"law": law}, TS, y, exc)
    b = drive(fmus["native"], {"law": canonical}, TS, y, exc)
    assert np.array_equal(a, b)



OTHER_LAW = json.dumps({"kind": "siso", "channels": [1], "blocks": [{"type": "gain", "k": 2.0}]})


@pytest.mark.parametrize(
    ("params", "named"),
    [
        ({"law": OTHER_LAW}, "controller.law: this native FMU holds"),
        ({"sample_period": 1e-3}, "controller.sample_period:"),
        ({"extra_delay": float("nan")}, "extra_delay: must be a finite number >= 0"),
        ({"extra_delay": 11 * TS}, "extra_delay: must be at most 10 sample periods"),
        ({"sensor_gain": float("nan")}, "sensor_gain: must be a finite number > 0"),
        ({"sample_period": float("inf")}, "sample_period: must be a finite number > 0"),
        ({"computation_delay": 2}, "computation_delay: must be 0 or 1"),
        ({"adc_bits": 0}, "adc_bits: must be an integer in 1..32"),
    ],
)
def test_bad_input_is_an_error_naming_the_parameter(fmus, capfd, params, named):
    log = exit_init_log(fmus["native"], params, capfd, "controller")
    lines = [line for line in log.splitlines() if named in line]
    assert len(lines) == 1, log
    if "law" in params:
        assert "rebuild with rotorcosim build-fmus --ssp YOUR_SYSTEM" in lines[0]


def test_reset_restarts_the_sample_clock(fmus):
    y, exc = _inputs(9, 80)
    first = drive(fmus["native"], {"extra_delay": 0.3 * TS}, TS / 4, y, exc)
    d = Driven(fmus["native"], "controller")
    try:
        d.initialize({"extra_delay": 0.3 * TS})
        for k in range(13):
            d.set({"ch_1.y": 1e-4})
            d.fmu.doStep(currentCommunicationPoint=k * TS / 4, communicationStepSize=TS / 4)
        d.fmu.reset()
        d.initialize({"extra_delay": 0.3 * TS})
        rows = [d.get(OUTPUTS)]
        for k in range(len(y)):
            d.set({f"ch_{j + 1}.y": y[k, j] for j in range(N_CH)} | {f"ch_{j + 1}.exc": exc[k, j] for j in range(N_CH)})
            d.fmu.doStep(currentCommunicationPoint=k * TS / 4, communicationStepSize=TS / 4)
            rows.append(d.get(OUTPUTS))
    finally:
        d.close()
    assert np.array_equal(np.array(rows), first)


def test_laws_collected_from_an_ssd_pair_with_its_periods():
    pairs = collect_laws([SHIP_SSD])
    periods = {ts for _, ts in pairs}
    assert periods == {TS, 1e-4}  # the default and the ship's parameters.ssv
    assert {law for law, _ in pairs} == {_ssv_law(ROOT / "examples" / "ship_rotor" / "law_pid.ssv")}


def test_runs_in_a_c_host_with_an_empty_environment(host, fmus, tmp_path):  # noqa: F811 - the fixture
    """H1's C host (no Python in the process, ``env -i``), 20 of 20 runs: re-instantiation, two instances
    and reset reproduce the first run; the outputs equal FMPy's. The input is the excitation of channel 3,
    which the default law does not use (c_k = e_k, linear: the host's doubled-input check holds)."""
    from twin import host_args, host_runs_agree, run

    fmu = fmus["native"]
    h, n = TS / 4, 200
    result = host_runs_agree(host_args(host, fmu, tmp_path / "my fmu", input_name="ch_3.exc", outputs=OUTPUTS,
                                       n_steps=n, h=h))
    ref = run(fmu, [{"ch_3.exc": 10.0 * np.sin(0.05 * k)} for k in range(n)], OUTPUTS, h=h)[-1]
    assert abs(ref[4]) > 1.0  # ch_3.u carries the sampled, delayed excitation
    np.testing.assert_array_equal(result, ref)


LIBCOSIM = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_step_size(step_size=int(sys.argv[3]))
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
out = {}
for path, name, inputs, outputs in json.loads(sys.argv[2]):
    s = ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name=name))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(s)}
    for k, v in inputs.items():
        ex.real_initial_value(s, vr[k], v)
    out[name] = (s, [vr[n] for n in outputs])
ex.simulate_until(int(sys.argv[1]) * int(sys.argv[3]))
print("RESULT" + json.dumps({n: obs.last_real_values(s, vrs) for n, (s, vrs) in out.items()}))
"""


def test_libcosim_steps_the_native_controller_and_amplifier(fmus, tmp_path):
    """Another FMI master (libcosim, in a subprocess) loads both native FMUs side by side with constant
    inputs; the last outputs equal FMPy's on the same FMUs (libcosim's times are integer nanoseconds, so
    the window ends differ by round-off: 1e-12)."""
    import subprocess
    import sys

    from twin import run

    from fmus.native.amplifier import build_native_amplifier

    amp = build_native_amplifier(tmp_path, platforms=("linux64",))
    n, h_ns = 50, 50_000  # h = Ts / 4
    ctl_in = {"ch_1.y": 2e-5, "ch_2.y": -1e-5, "ch_3.exc": 0.5}
    amp_in = {"axis_1.u": 1.5, "axis_1.x": 1e-4}
    amp_out = ["axis_1.F", "axis_1.i_c", "axis_1.i_1", "axis_1.i_2"]
    spec = [[str(fmus["native"]), "controller", ctl_in, OUTPUTS], [str(amp), "amplifier", amp_in, amp_out]]
    proc = subprocess.run([sys.executable, "-c", LIBCOSIM, str(n), json.dumps(spec), str(h_ns)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = json.loads(proc.stdout.split("RESULT", 1)[1])
    h = h_ns * 1e-9
    for name, fmu, inputs, outputs in (("controller", fmus["native"], ctl_in, OUTPUTS),
                                       ("amplifier", amp, amp_in, amp_out)):
        ref = run(fmu, [inputs] * n, outputs, h=h)[-1]
        assert np.abs(ref).max() > 0.1
        np.testing.assert_allclose(got[name], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
