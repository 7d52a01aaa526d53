"""Bad measured data for ``rotorcosim calibrate``: one line naming the file and column, exit code 2."""

from __future__ import annotations

import re

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.dataset import write_dataset
from orchestrator.frf import FrfEstimate


def _dataset(path, f, *, inputs=("exc_DE_x",), outputs=("y_DE_x",), units="V/V"):
    H = np.full((len(f), len(outputs), len(inputs)), 0.1 + 0.01j)
    write_dataset(path, FrfEstimate(np.asarray(f), H, np.ones(H.shape), inputs, outputs, units=units))
    return path


def _run(system, data, tmp_path, capsys):
    rc = main(["calibrate", str(system), "--data", str(data), "--out", str(tmp_path / "cal"),
               "--scheduler", "serial"])
    err = capsys.readouterr().err.strip()
    return rc, err


F = np.geomspace(5, 1000, 20)


@pytest.mark.parametrize("case, pattern", [
    ("unknown_connector", r"exc_XX"),
    ("wrong_units", r"units"),
    ("nan", r"\.csv:\d+: column \d+ \(magnitude_db\)"),
    ("too_few_points", r"only 5 data rows"),
    ("above_nyquist", r"Nyquist"),
    ("noise_contradicts_coherence", r"dataset\.toml: experiment\.noise_relative: 0\.2 contradicts the coherence"),
    ("averages_without_coherence", r"dataset\.toml: experiment\.averages: .*no channel has a coherence"),
    ("different_grids", r"column frequency_hz: grid differs"),
    ("partial_without_channels", r"experiment\.complete: false and no channel was recorded: closed loop unstable"),
])
def test_bad_dataset_gets_one_line_naming_file_and_column(built_examples, tmp_path, capsys, case, pattern):
    system = built_examples / "hmbtr"
    data = tmp_path / "data"
    if case == "unknown_connector":
        _dataset(data, F, inputs=("exc_XX",))
    elif case == "wrong_units":
        _dataset(data, F, units="m/N")
    elif case == "nan":
        _dataset(data, F)
        csv = next(data.glob("*.csv"))
        lines = csv.read_text().splitlines()
        lines[3] = re.sub(r",[^,]+,", ",nan,", lines[3], count=1)
        csv.write_text("\n".join(lines) + "\n")
    elif case == "too_few_points":
        _dataset(data, F[:5])
    elif case == "above_nyquist":
        _dataset(data, np.geomspace(5, 30000, 20))  # above the Nyquist frequency of any step of the example
    elif case in ("noise_contradicts_coherence", "averages_without_coherence"):
        H = np.full((len(F), 1, 1), 0.1 + 0.01j)
        coh = np.full(H.shape, 0.98 if case == "noise_contradicts_coherence" else 1.0)
        write_dataset(data, FrfEstimate(F, H, coh, ("exc_DE_x",), ("y_DE_x",), units="V/V"))
        toml = data / "dataset.toml"
        # 0.98 with 16 averages implies an RMS relative error of 0.036 per line, not 0.2.
        extra = "averages = 16\nnoise_relative = 0.2\n" if case == "noise_contradicts_coherence" else "averages = 16\n"
        toml.write_text(toml.read_text().replace("[experiment]\n", "[experiment]\n" + extra, 1))
    elif case == "different_grids":
        _dataset(data, F, inputs=("exc_DE_x", "exc_NDE_x"))
        csv = sorted(data.glob("*.csv"))[1]
        lines = csv.read_text().splitlines()
        lines[2] = re.sub(r"^[^,]+", "7.5", lines[2])
        csv.write_text("\n".join(lines) + "\n")
    elif case == "partial_without_channels":
        data.mkdir()
        (data / "dataset.toml").write_text('[experiment]\nkind = "frf"\ncomplete = false\n'
                                           'reason = "closed loop unstable (pole at 475 Hz, |z| = 1.005)"\n')
    rc, err = _run(system, data, tmp_path, capsys)
    assert rc == 2
    assert len(err.splitlines()) == 1
    assert str(data) in err
    assert re.search(pattern, err), err
