"""What the project's pythonfmu slaves share: declaring a Real with its unit and direct dependencies.

``fmus/build.py`` writes ``fmi_units`` into the modelDescription's units and ``fmi_dependencies`` into
``ModelStructure/Outputs`` (pythonfmu 0.7 writes neither). Imported only by ``slave.py`` modules.
"""

from __future__ import annotations

import json
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Initial, Real

#: Written into an FMU's resources by ``fmus/build.py``: the variable names in value-reference order.
INTERFACE_FILE = "rotorcosim_interface.json"


class DeclaredVariables:
    """Mixin for a ``pythonfmu.Fmi2Slave``: call :meth:`_init_declarations` in ``__init__``, then
    :meth:`_real` for every Real variable."""

    def _init_declarations(self) -> None:
        self.fmi_units: dict[str, str] = {}
        self.fmi_dependencies: dict[str, list[str]] = {}

    def _check_interface(self) -> None:
        """Refuse to run inside an FMU whose modelDescription was built for another set of variables.

        In a process that has already imported ``fmus`` (our own orchestrator), an FMU runs today's slave code,
        whatever version built it; if the variables differ, the value references would address the wrong ones.
        """
        file = Path(str(getattr(self, "resources", "") or "")) / INTERFACE_FILE
        if not file.is_file():
            return  # at build time, or an FMU built before the check existed
        built = json.loads(file.read_text())
        now = [v.name for v in self.vars.values()]
        if built != now:
            raise RuntimeError(f"{type(self).__name__}: this FMU was built by another version of rotorcosim "
                               f"({len(built)} variables, this code has {len(now)}); rebuild it with "
                               "'rotorcosim build-fmus'")

    def _real(self, name, unit, description, causality, *, variability=None, getter, setter=None, depends=()):
        """Register Real ``name`` [``unit``]; an output depends directly only on the inputs in ``depends``."""
        initial = Fmi2Initial.calculated if causality == Fmi2Causality.output else None
        self.register_variable(
            Real(name, causality=causality, description=description, variability=variability, initial=initial,
                 getter=getter, setter=setter),
            nested=False,
        )
        self.fmi_units[name] = unit
        if causality == Fmi2Causality.output:
            self.fmi_dependencies[name] = list(depends)
