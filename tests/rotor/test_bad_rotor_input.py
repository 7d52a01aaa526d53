"""Bad rotor input that used to be accepted with nonsense results, or failed with unclear errors (issue 14,
item 6d): each gives a one-line error naming the file (or option) and the field, exit code 2."""

import pytest

from orchestrator.cli import main

GOOD = """kind = "fe"
[[materials]]
name = "steel"
youngs_modulus = 2.1e11
poisson = 0.3
density = 7800.0
[[shaft]]
length = 1.0
outer_diameter = 0.05
material = "steel"
n_elements = 4
[[disks]]
node = 2
outer_diameter = 0.2
inner_diameter = 0.05
thickness = 0.03
material = "steel"
[[bearings]]
node = 0
kxx = 1e7
kyy = 1e7
[[bearings]]
node = 4
kxx = 1e7
kyy = 1e7
"""

STEEL2 = '[[materials]]\nname = "steel"\nyoungs_modulus = 1.0e11\npoisson = 0.3\ndensity = 7800.0\n'

CASES = [
    ("duplicate material", lambda t: t.replace("[[shaft]]", STEEL2 + "[[shaft]]"), "materials[1].name",
     "duplicate material name"),
    ("poisson vs G", lambda t: t.replace("poisson = 0.3", "poisson = 0.3\nshear_modulus = 5e10"),
     "materials[0].shear_modulus", "inconsistent"),
    ("disk inner >= outer", lambda t: t.replace("inner_diameter = 0.05", "inner_diameter = 0.25"),
     "disks[0].inner_diameter", "smaller than outer_diameter"),
    ("E = 1e300", lambda t: t.replace("2.1e11", "1e300"), "materials[0].youngs_modulus", "implausibly large"),
    ("E = 1e15", lambda t: t.replace("2.1e11", "1e15"), "materials[0].youngs_modulus", "is not a material"),
    ("bearing node2 = node", lambda t: t.replace("node = 4\nkxx", "node = 4\nnode2 = 4\nkxx"), "bearings[1].node2",
     "own node"),
    ("length 1e300", lambda t: t.replace("length = 1.0", "length = 1e300"), "shaft[0].length", "implausibly large"),
    ("length 1e6", lambda t: t.replace("length = 1.0", "length = 1e6"), "shaft[0].length", "not a rotor dimension"),
    ("huge integer", lambda t: t.replace("n_elements = 4", "n_elements = " + "9" * 400), "shaft[0].n_elements",
     "digit"),
    ("too many elements", lambda t: t.replace("n_elements = 4", "n_elements = 5000"), "shaft",
     "at most 1000"),
    ("empty speed list", lambda t: t.replace("node = 0\nkxx = 1e7", "node = 0\nspeeds_rpm = []\nkxx = 1e7"),
     "bearings[0].speeds_rpm", "empty list"),
]


@pytest.mark.parametrize(("what", "edit", "field", "message"), CASES, ids=[c[0] for c in CASES])
def test_bad_rotor_file_one_line_error(tmp_path, capsys, what, edit, field, message):
    p = tmp_path / "rotor.toml"
    p.write_text(edit(GOOD))
    assert main(["modes", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert str(p) in err and field in err and message in err, err


@pytest.mark.parametrize(
    ("what", "content", "message"),
    [
        ("binary", b"\x00\x01\x02\xff\xfe kind", "not a UTF-8 text file"),
        ("latin-1", 'kind = "fe"\nname = "Käfig"\n'.encode("latin-1"), "not a UTF-8 text file"),
        ("deep nesting", ("x = " + "[" * 100_000 + "]" * 100_000).encode(), "invalid TOML"),
    ],
)
def test_unreadable_rotor_file_one_line_error(tmp_path, capsys, what, content, message):
    p = tmp_path / "rotor.toml"
    p.write_bytes(content)
    assert main(["modes", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(p) in err and message in err, err


def test_directory_and_oversized_files_are_refused_up_front(tmp_path, capsys):
    assert main(["modes", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:  # sparse: 50 MB without writing them
        fh.truncate(50_000_000)
    assert main(["modes", str(big)]) == 2
    err = capsys.readouterr().err
    assert "50 MB refused" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["modes", "R", "--speed-rpm", "nan"], "--speed-rpm"),
        (["modes", "R", "--n-modes", "0"], "--n-modes"),
        (["modes", "R", "--n-modes", "-3"], "--n-modes"),
        (["campbell", "R", "--speeds-rpm", "0:1000:11", "--n-modes", "0"], "--n-modes"),
        (["campbell", "R", "--speeds-rpm", "0:inf:11"], "--speeds-rpm"),
    ],
)
def test_bad_cli_options_one_line_error(tmp_path, capsys, argv, field):
    p = tmp_path / "rotor.toml"
    p.write_text(GOOD)
    assert main([str(p) if a == "R" else a for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err, err
