"""Viscoelastic ring supports (generalized Maxwell / Prony material with temperature shift) and the
magnetic springs of the PMB rotor (seed 000). See docs/support.md.

Modules: :mod:`~fmus.support.prony`, :mod:`~fmus.support.temperature`, :mod:`~fmus.support.material`,
:mod:`~fmus.support.ring`, :mod:`~fmus.support.element`, :mod:`~fmus.support.pmb`,
:mod:`~fmus.support.isotherms`, :mod:`~fmus.support.fit`, :mod:`~fmus.support.catalog`,
:mod:`~fmus.support.plot`; the FMU adapter is :mod:`~fmus.support.slave`.
"""
