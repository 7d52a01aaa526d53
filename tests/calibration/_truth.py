"""The "measured" FRF datasets of the calibration tests: the analytic loop of a truth configuration (an SSP
system with overrides the code under test never sees), with measurement noise and a band of lost coherence."""

from __future__ import annotations

import numpy as np

from orchestrator.dataset import write_dataset
from orchestrator.frf import FrfEstimate
from orchestrator.linear_providers import loop_from_system
from orchestrator.linear_system import frequency_response
from orchestrator.master import load_system

H = 2e-4
FREQ = np.geomspace(5.0, 1000.0, 90)


def truth_dataset(system_dir, out, truth: dict, *, noise=0.01, seed=0):
    """FRFs of the truth configuration of ``system_dir`` (exc -> sensor volts) with noise and a coherence gap."""
    system = load_system(system_dir, overrides=truth)
    try:
        # At the system's declared step: the one ``calibrate`` models the data with.
        ss = loop_from_system(system, step_size=system.structure.step_size or H,
                              algorithm="gauss_seidel").state_space()
    finally:
        system.close()
    cols = [list(ss.input_labels).index(n) for n in ("exc_DE_x", "exc_NDE_x")]  # the V/V channels
    Hm = frequency_response(ss, FREQ)[:, :, cols]  # (n_f, n_out, n_in)
    rng = np.random.default_rng(seed)
    coh = np.full(Hm.shape, 0.98)
    band = (FREQ > 55) & (FREQ < 70)  # a band of lost coherence (e.g. a mains harmonic)
    coh[band] = 0.6
    sigma = noise * np.where(band, 5.0, 1.0)[:, None, None]
    Hm = Hm * (1 + sigma * (rng.normal(size=Hm.shape) + 1j * rng.normal(size=Hm.shape)) / np.sqrt(2))
    est = FrfEstimate(FREQ, Hm, coh, ("exc_DE_x", "exc_NDE_x"), tuple(ss.output_labels), units="V/V",
                      kind="multisine")
    write_dataset(out, est, system="hmbtr", description="synthetic truth configuration")
    return out


def timeseries_dataset(system_dir, out, truth: dict, *, n: int, seed: int, amplitude=0.05, noise_rms=1e-5):
    """Random-excitation records of the system (``truth`` overrides applied), one excited input per file.

    The records come from the exact co-simulation model: at h = Ts/N the loop is periodic at the record rate
    (its time-invariant average is exact in frequency response only). White excitation of ``amplitude`` [V]
    rms on each ``exc_*`` input in turn, output noise ``noise_rms`` [V]; ``n`` samples at the system's step.
    Returns the dataset folder.
    """
    system = load_system(system_dir, overrides=truth)
    h = system.structure.step_size
    ss = loop_from_system(system, step_size=h, algorithm="gauss_seidel").periodic_system()
    system.close()
    rng = np.random.default_rng(seed)
    t = np.arange(n) * h
    out.mkdir(parents=True)
    channels = []
    for k, name in enumerate(ss.inputs):
        if not name.startswith("exc_"):
            continue
        U = np.zeros((len(ss.inputs), n))
        U[k] = amplitude * rng.normal(size=n)
        Y = ss.simulate(U)
        Y = Y + noise_rms * rng.normal(size=Y.shape)
        cols = {"time_s": t, **{i: U[j] for j, i in enumerate(ss.inputs) if i.startswith("exc_")},
                **{o: Y[j] for j, o in enumerate(ss.outputs)}}
        file = f"run_{name}.csv"
        np.savetxt(out / file, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols),
                   comments="")
        channels.append(f'[[channels]]\nfile = "{file}"\ninput = "{name}"\nunits = "V"\n')
    (out / "dataset.toml").write_text('[experiment]\nkind = "timeseries"\nsystem = "hmbtr"\n\n' + "\n".join(channels))
    return out
