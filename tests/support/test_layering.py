"""Physics modules of fmus/support import no FMI code; only slave.py does (ARCHITECTURE.md)."""

import ast
from pathlib import Path

import fmus.support

FMI_PACKAGES = {"pythonfmu", "fmpy", "libcosimpy"}


def _imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def test_only_the_slave_imports_fmi_code():
    folder = Path(fmus.support.__file__).parent
    offenders = {
        p.name for p in folder.glob("*.py") if p.name != "slave.py" and _imported_roots(p) & FMI_PACKAGES
    }
    assert offenders == set()
    assert _imported_roots(folder / "slave.py") & FMI_PACKAGES == {"pythonfmu"}
