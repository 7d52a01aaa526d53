"""Temp space: a 200-run Dask sweep and 20 runs in one process leave the temp folder as they found it.

Each run loads the system (a folder, or the same system as a ``.ssp`` archive that is unpacked per run and
removed by ``System.close``), which unpacks its FMU: from the content-addressed cache, which must end with
exactly one entry for the one distinct FMU archive. Archives with too many members are refused.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from _hostile import ROOT, record_case

from orchestrator.errors import FmuError

N_SWEEP = 200  # runs through a Dask LocalCluster of 2 worker processes
N_IN_PROCESS = 20  # runs in one process (half from the .ssp archive)


def _files(folder: Path) -> dict[str, int]:
    """Relative path -> size of every file below ``folder``."""
    return {str(p.relative_to(folder)): p.stat().st_size for p in folder.rglob("*") if p.is_file()}


def _runs(system, archive, n_in_process, n_sweep, env):
    script = Path(__file__).with_name("_temp_runs.py")
    proc = subprocess.run([sys.executable, str(script), str(system), str(archive), str(n_in_process), str(n_sweep)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_200_run_sweep_leaves_temp_as_found(hostile_system, tmp_path):
    """No file of rotorcosim's is left in the temp folder, and the FMU cache holds one entry."""
    archive = tmp_path / "hostile.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        for f in hostile_system.rglob("*"):
            if f.is_file():
                z.write(f, f.relative_to(hostile_system).as_posix())
    tmp, cache = tmp_path / "tmp", tmp_path / "cache"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp), "ROTORCOSIM_FMU_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    out = _runs(hostile_system, archive, N_IN_PROCESS, N_SWEEP, env)
    assert out["in_process"] == pytest.approx([0.1] * N_IN_PROCESS, abs=1e-12)  # y_ramp = t at t = 0.1 s
    assert out["sweep"] == pytest.approx([0.1] * N_SWEEP, abs=1e-12)
    # Dask's worker scratch folder keeps two empty lock files; nothing of rotorcosim's stays.
    assert _files(tmp) in ({}, {"dask-scratch-space/global.lock": 0, "dask-scratch-space/purge.lock": 0})
    assert len([p for p in cache.iterdir() if not p.name.startswith(".")]) == 1  # one FMU, one entry
    record_case("temp space", f"{N_IN_PROCESS} + {N_SWEEP}-run sweep leave temp unchanged", clear_error=True)


def test_fmu_with_too_many_members_is_refused(tmp_path, hostile_fmu, monkeypatch):
    from orchestrator import fmu_cache
    from orchestrator.fmu import read_description

    monkeypatch.setenv("ROTORCOSIM_FMU_CACHE", str(tmp_path / "cache"))
    bomb = tmp_path / "many.fmu"
    with zipfile.ZipFile(hostile_fmu) as src, zipfile.ZipFile(bomb, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, src.read(info))
        for i in range(fmu_cache.MAX_FMU_MEMBERS + 1 - len(src.infolist())):
            dst.writestr(f"resources/junk/{i}", b"")
    with pytest.raises(FmuError) as err:
        read_description(bomb, component="many")
    msg = str(err.value)
    assert "component 'many'" in msg and f"more than the limit of {fmu_cache.MAX_FMU_MEMBERS}" in msg
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").iterdir())
    record_case("temp space", "FMU with 20,001 members", clear_error=True)


def test_cache_reuses_and_prunes(tmp_path, hostile_fmu, monkeypatch):
    from orchestrator import fmu_cache
    from orchestrator.fmu import read_description

    monkeypatch.setenv("ROTORCOSIM_FMU_CACHE", str(tmp_path / "cache"))
    copy = tmp_path / "elsewhere" / "copy.fmu"
    copy.parent.mkdir()
    copy.write_bytes(hostile_fmu.read_bytes())
    a = read_description(hostile_fmu, component="a").unzip_dir
    b = read_description(copy, component="b").unzip_dir
    assert a == b and a.parent == tmp_path / "cache"  # same content, one entry
    assert (a / "modelDescription.xml").is_file()
    os.utime(a, (0, 0))  # last used in 1970
    assert fmu_cache.prune(max_age_days=1)["removed"] == 1
    assert not a.exists()
    assert read_description(copy, component="b").unzip_dir == a and a.exists()  # unpacked again on use
    copy.unlink()  # its source archive gone: kept while in use, pruned once unused for an hour
    assert fmu_cache.prune()["removed"] == 0
    os.utime(a, (time.time() - 2 * fmu_cache.GRACE_S,) * 2)
    assert fmu_cache.prune()["removed"] == 1 and not a.exists()


def test_cache_command(tmp_path, hostile_fmu, monkeypatch, capsys):
    from orchestrator.cli import main
    from orchestrator.fmu import read_description

    monkeypatch.setenv("ROTORCOSIM_FMU_CACHE", str(tmp_path / "cache"))
    read_description(hostile_fmu, component="a")
    assert main(["cache", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert listed["entries"] == 1 and listed["items"][0]["source"] == str(hostile_fmu.resolve())
    assert listed["bytes"] == sum(i.file_size for i in zipfile.ZipFile(hostile_fmu).infolist())
    assert main(["cache", "--prune", "--json"]) == 0  # just used: kept
    assert json.loads(capsys.readouterr().out)["removed"] == 0
    assert main(["cache", "--clear", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["removed"] == 1
    assert not any((tmp_path / "cache").iterdir())
