"""``rotorcosim build-fmus`` and ``rotorcosim doctor`` called in-process through the CLI."""

import json

from fmpy.validation import validate_fmu

from orchestrator.cli import main


def test_doctor_reports_every_check_ok_on_this_machine(capsys):
    assert main(["doctor", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["ok"] is True
    names = {c["check"] for c in result["checks"]}
    assert {"import pythonfmu", "libpython shared library", "build + validate + step a tiny FMU"} <= names
    by_name = {c["check"].split(":")[0]: c for c in result["checks"]}
    native = by_name["native FMU"]
    assert native["ok"] and "C host exit 0" in native["detail"]
    # What a non-Python host sees of a pythonfmu FMU: the missing libpython, and that preloading it works.
    py = next(c for c in result["checks"] if c["check"].startswith("pythonfmu FMU in a non-Python host"))
    # (With the preload it runs, but pythonfmu 0.7 crashes at exit in some runs: not asserted.)
    assert "_Py_" in py["detail"] and "with LD_PRELOAD=" in py["detail"]


def test_build_fmus_builds_a_rotor_from_a_definition_and_prints_the_paths(tmp_path, rotor_model, capsys):
    from fmus.rotor.slave import save_model_npz

    rotor = save_model_npz(rotor_model, tmp_path / "two_mass.npz")
    assert (
        main(
            [
                "build-fmus",
                "--out",
                str(tmp_path / "out"),
                "--rotor",
                str(rotor),
                "--name",
                "two_mass",
                "--json",
            ]
        )
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    paths = result["fmus"]
    assert any(p.endswith("amplifier.fmu") for p in paths)
    assert any(p.endswith("controller.fmu") for p in paths)
    built = [p for p in paths if p.endswith("two_mass.fmu")]
    assert len(built) == 1 and validate_fmu(built[0]) == []


def test_build_fmus_bad_rotor_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["build-fmus", "--out", str(tmp_path), "--rotor", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert "missing.toml" in err and len(err.strip().splitlines()) == 1
