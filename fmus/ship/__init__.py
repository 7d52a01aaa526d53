"""Ship seakeeping: hull, hydrodynamic database (Capytaine BEM, cached), sea states, Cummins time domain,
base motion at a rotor mount point. See docs/ship.md.

Public API: :func:`fmus.ship.hydrodb.load_hydrodb`, :class:`fmus.ship.seakeeping.Seakeeping`,
:class:`fmus.ship.seakeeping.SeakeepingStepper`, :class:`fmus.ship.waves.RegularWave`,
:class:`fmus.ship.waves.JonswapSea`, :func:`fmus.ship.kinematics.mount_point_motion`.
(No imports here: importing the package must stay free of side effects and of Capytaine.)
"""
