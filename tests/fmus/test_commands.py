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


USER_LAW = '{"kind": "siso", "channels": [1], "blocks": [{"type": "pid", "kp": 1.25, "ki": 0.0, "kd": 0.003}]}'


def _user_system(folder):
    folder.mkdir()
    (folder / "my_law.ssv").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
        'version="1.0" name="mine"><ssv:Parameters>'
        f"<ssv:Parameter name=\"controller.law\"><ssv:String value='{USER_LAW}'/></ssv:Parameter>"
        '<ssv:Parameter name="controller.sample_period"><ssv:Real value="1e-4"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet>\n")
    return folder


def _initializes(fmu, start_values, where) -> bool:
    from fmpy import extract, simulate_fmu

    # Unpacked into the test's folder: simulate_fmu leaves its own temporary copy behind when it raises.
    unzipped = extract(str(fmu), unzipdir=str(where))
    try:
        simulate_fmu(unzipped, start_values=start_values, stop_time=1e-3, output_interval=1e-4)
    except Exception:  # noqa: BLE001 - FMPy raises a plain Exception on fmi2Error
        return False
    return True


def test_build_fmus_ssp_designs_a_users_own_law_into_the_native_controller(tmp_path, capsys):
    """A law that is in no example runs in the native controller once its system is given with --ssp;
    a law in neither is still refused at initialization."""
    system = _user_system(tmp_path / "my_system")
    assert main(["build-fmus", "--out", str(tmp_path / "out"), "--examples", "", "--ssp", str(system),
                 "--json"]) == 0
    fmu = next(p for p in json.loads(capsys.readouterr().out)["fmus"] if p.endswith("controller.fmu"))
    assert _initializes(fmu, {"law": USER_LAW, "sample_period": 1e-4}, tmp_path / "run_1")
    other = USER_LAW.replace("1.25", "1.5")
    assert not _initializes(fmu, {"law": other, "sample_period": 1e-4}, tmp_path / "run_2")


def test_build_fmus_ssp_bad_path_and_python_are_one_line_errors(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("x")
    for extra in (["--ssp", str(tmp_path / "missing")], ["--ssp", str(tmp_path / "notes.txt")],
                  ["--ssp", str(_user_system(tmp_path / "s")), "--python"]):
        assert main(["build-fmus", "--out", str(tmp_path / "out"), "--examples", "", *extra]) == 2
        err = capsys.readouterr().err
        assert "--ssp" in err and len(err.strip().splitlines()) == 1, err
