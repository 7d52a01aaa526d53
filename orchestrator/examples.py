"""Put built FMUs where the example systems expect them.

An example's ``SystemStructure.ssd`` names its FMUs as ``resources/<name>.fmu`` (the SSP directory layout).
:func:`install_fmus` copies every such FMU from the build folder into the example's ``resources/``;
a rotor FMU ``<name>_rotor.fmu`` is (re)built first from ``examples/<name>/rotor.toml`` when that
file exists. Both the copies and the build folder are build outputs, never committed.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from fmus.build import build_any

_SOURCE = re.compile(r'source="resources/([^"/]+)\.fmu"')
# A connection into a rotor's frame-rotation input: physics only the pythonfmu rotor has (fmus/native/rotor.py).
_ROTATING_BASE = re.compile(r'endConnector="base\.(w[xyz]|alphaz)"')


def referenced_fmus(example_dir: Path) -> list[str]:
    """FMU names an example's SSDs (``SystemStructure.ssd`` and any other ``*.ssd`` beside it) reference under
    ``resources/``."""
    return sorted({name for ssd in Path(example_dir).glob("*.ssd") for name in _SOURCE.findall(ssd.read_text())})


def install_fmus(build_dir: Path, examples_root: Path, *, native: bool = False) -> list[Path]:
    """Copy the FMUs every example references from ``build_dir`` (building missing rotors). Returns copies.

    ``native``: rotors are rebuilt as native (C) FMUs (fmus/native), except in an example whose SSD drives a
    frame rotation input (``base.w*``, ``base.alphaz``): that needs the pythonfmu rotor."""
    build_dir, examples_root = Path(build_dir), Path(examples_root)
    installed, rebuilt = [], set()
    for example in sorted(p for p in examples_root.iterdir() if p.is_dir()):
        for name in referenced_fmus(example):
            built = build_dir / f"{name}.fmu"
            rotor = examples_root / name[: -len("_rotor")] / "rotor.toml" if name.endswith("_rotor") else None
            if rotor is not None and rotor.exists() and name not in rebuilt:
                # Always rebuilt: an FMU from an older slave would be run by today's code in-process (Python
                # reuses the imported fmus package) with yesterday's value references.
                rotates = any(_ROTATING_BASE.search(ssd.read_text()) for ssd in example.glob("*.ssd"))
                built = build_any("rotor", build_dir, native=native and not rotates, rotor_definition=rotor, name=name)
                rebuilt.add(name)
            if built.exists():
                (example / "resources").mkdir(exist_ok=True)
                target = example / "resources" / built.name
                shutil.copy2(built, target)
                installed.append(target)
    return installed
