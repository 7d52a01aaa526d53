"""Helpers of the reliability suite (imported as a plain module): the hostile system, the CLI, case records."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

SOURCES = Path(__file__).parent / "fmu_sources"
ROOT = Path(__file__).resolve().parents[2]
#: Where the session's case records go (JSON), if set; ``tests/reliability/report.py`` renders them into
#: docs/reliability.md.
SUMMARY = os.environ.get("ROTORCOSIM_RELIABILITY_SUMMARY")
CASES: list[dict] = []

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:rc="urn:rotorcosim" version="{version}" name="hostile">
<ssd:System name="sys">
 <ssd:Connectors>
  <ssd:Connector name="y_ramp" kind="output"><ssc:Real/></ssd:Connector>
  <ssd:Connector name="y_hostile" kind="output"><ssc:Real/></ssd:Connector>
 </ssd:Connectors>
 <ssd:Elements>
  <ssd:Component name="ramp" source="resources/Hostile.fmu">
   <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
  </ssd:Component>
  <ssd:Component name="hostile" source="resources/Hostile.fmu">
   <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
  </ssd:Component>
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startElement="ramp" startConnector="y" endConnector="y_ramp"/>
  <ssd:Connection startElement="hostile" startConnector="y" endConnector="y_hostile"/>
 </ssd:Connections>
</ssd:System>
<ssd:DefaultExperiment startTime="0.0" stopTime="{stop}">
 <ssd:Annotations><ssc:Annotation type="org.rotorcosim.step"><rc:Step size="{step}"/></ssc:Annotation>
 </ssd:Annotations>
</ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def write_system(folder: Path, fmu: Path, *, stop: float = 1.0, step: float = 0.01, version: str = "1.0") -> Path:
    """Write the two-instance hostile system into ``folder``; return the folder."""
    (folder / "resources").mkdir(parents=True, exist_ok=True)
    shutil.copy(fmu, folder / "resources" / "Hostile.fmu")
    (folder / "SystemStructure.ssd").write_text(SSD.format(stop=stop, step=step, version=version), encoding="utf-8")
    return folder


def cli(*args, timeout: float = 120.0, env=None, **popen) -> subprocess.CompletedProcess:
    """Run ``python -m orchestrator`` (the ``rotorcosim`` CLI) in a child process."""
    return subprocess.run(
        [sys.executable, "-m", "orchestrator", *map(str, args)],
        capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env, **popen,
    )


def record_case(category: str, case: str, *, clear_error: bool, isolated: bool = False,
                rows_kept: bool | None = None, message: str = "") -> None:
    """Note one hostile case for the summary (written at the end of the session)."""
    CASES.append({"category": category, "case": case, "clear_error": bool(clear_error),
                   "isolated": bool(isolated), "rows_kept": rows_kept, "message": message[:300]})


def sweep_point(args):
    """A sweep point on a worker: the hostile system with ``(folder, mode)``; returns the last ``y_ramp``."""
    import numpy as np

    from orchestrator.master import SystemSimulator

    folder, mode = args
    sim = SystemSimulator(str(folder), overrides=(("hostile.mode", mode),))
    y = sim({}, step_size=0.01, n_steps=100, outputs=["y_ramp", "y_hostile"])
    return float(np.asarray(y["y_ramp"])[-1])
