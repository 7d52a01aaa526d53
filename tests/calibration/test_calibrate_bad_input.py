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
        _dataset(data, np.geomspace(5, 3000, 20))
    rc, err = _run(system, data, tmp_path, capsys)
    assert rc == 2
    assert len(err.splitlines()) == 1
    assert str(data) in err
    assert re.search(pattern, err), err
