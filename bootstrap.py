#!/usr/bin/env python3
"""Set up a local virtual environment and run the flagship demo or the test suite.

Usage (from the repository root, on a machine that has only ``python3``)::

    python3 bootstrap.py demo     # set up .venv, then run the flagship demo into build/demo/
    python3 bootstrap.py test     # set up .venv (with test extras), then run the whole test suite

Extra arguments after ``test`` are passed to pytest. The environment is re-installed only when
``pyproject.toml`` changes (a hash stamp is kept in ``.venv``). Uses only the standard library.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"


def _venv_python() -> Path:
    return VENV / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def _stamp() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()


def ensure_environment() -> Path:
    """Create ``.venv`` and install the project with its test extras when out of date."""
    python = _venv_python()
    stamp_file = VENV / ".rotorcosim-stamp"
    if python.exists() and stamp_file.exists() and stamp_file.read_text() == _stamp():
        return python
    if not python.exists():
        print(f"bootstrap: creating virtual environment in {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True, clear=False).create(VENV)
    run = [str(python), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    subprocess.run([*run, "--upgrade", "pip"], check=True)
    print("bootstrap: installing rotorcosim and its dependencies (first run takes a few minutes)", flush=True)
    subprocess.run([*run, "-e", f"{ROOT}[test]"], check=True)
    stamp_file.write_text(_stamp())
    return python


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in {"demo", "test"}:
        print(__doc__)
        return 2
    python = ensure_environment()
    env = dict(os.environ, MPLBACKEND="Agg")
    if argv[0] == "demo":
        cmd = [str(python), "-m", "orchestrator", "demo", "--out", str(ROOT / "build" / "demo"), *argv[1:]]
    else:
        cmd = [str(python), "-m", "pytest", *argv[1:]]
    return subprocess.run(cmd, cwd=ROOT, env=env).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
