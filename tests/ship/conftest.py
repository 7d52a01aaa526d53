"""Shared fixtures of the ship tests: the cached VLCC database and its seakeeping model (built once)."""

from pathlib import Path

import pytest

from fmus.ship.hydrodb import load_hydrodb
from fmus.ship.seakeeping import Seakeeping

REPO = Path(__file__).resolve().parents[2]
HYDRO = REPO / "examples" / "ship_rotor" / "hydro"


@pytest.fixture(scope="session")
def vlcc_db():
    return load_hydrodb(HYDRO / "vlcc_hydrodb.nc")


@pytest.fixture(scope="session")
def vlcc(vlcc_db):
    return Seakeeping(vlcc_db)


@pytest.fixture(scope="session")
def hydro_dir():
    return HYDRO
