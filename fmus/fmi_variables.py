"""What the project's pythonfmu slaves share: declaring a Real with its unit and direct dependencies.

``fmus/build.py`` writes ``fmi_units`` into the modelDescription's units and ``fmi_dependencies`` into
``ModelStructure/Outputs`` (pythonfmu 0.7 writes neither). Imported only by ``slave.py`` modules.
"""

from __future__ import annotations

from pythonfmu import Fmi2Causality, Fmi2Initial, Real


class DeclaredVariables:
    """Mixin for a ``pythonfmu.Fmi2Slave``: call :meth:`_init_declarations` in ``__init__``, then
    :meth:`_real` for every Real variable."""

    def _init_declarations(self) -> None:
        self.fmi_units: dict[str, str] = {}
        self.fmi_dependencies: dict[str, list[str]] = {}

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
