"""Example materials of the PMB rotor (seed 000): documented, ASSUMED Prony series for Shore A40 butyl and
Shore A20 elastomer. ``examples/pmb_viscoelastic/materials/make_materials.py`` writes them as TOML.

The seed (Marth et al.) publishes no Prony coefficients. These files are ASSUMED, plausible materials built
from typical published values; they are not the seed's measured data. Construction, all stated in the files:

1. Quasi-static modulus from the Shore A hardness by Gent's relation (Gent 1958, as used in ISO 7619 practice)
   ``E [MPa] = 0.0981 (56 + 7.66 s) / (0.137505 (254 - 2.54 s))`` -> 1.70 MPa for A40, 0.73 MPa for A20.
2. Relaxation spectrum: two Maxwell terms per decade, tau_n = 1e-6 ... 10 s (15 terms), moduli following
   a power law E_n ~ tau_n^-0.3 (a rubbery-region spectrum slope; gives a loss factor that rises slowly with
   frequency), scaled so that at 10 Hz and 25 degC the loss factor has the level stated below.
3. Loss-factor levels: manufacturer-type data for Shore A40 butyl eta(10 Hz) = 0.40 (butyl is a
   high-damping elastomer, typical tan delta 0.3-0.5 at room temperature and low audio frequencies); the
   seed's measured A40 is "50 % stiffer with 30 % lower loss factor" than the manufacturer data, so the
   shipped A40 has E'(10 Hz) = 1.5 x and eta(10 Hz) = 0.7 x the manufacturer-type curve. Shore A20 (the
   seed had only manufacturer data): eta(10 Hz) = 0.35, E0 from Gent.
4. Shift law WLF. A40: polyisobutylene constants (Ferry, Viscoelastic Properties of Polymers, 3rd ed.,
   Table 11-II: c1 = 8.61, c2 = 200.4 K at 298.2 K, T_g = 205 K) as a stand-in for butyl. A20: the "universal"
   constants c1g = 17.44, c2g = 51.6 K at an assumed T_g = -60 degC, moved to T_ref = 25 degC
   (c1 = c1g c2g / (c2g + T_ref - T_g), c2 = c2g + T_ref - T_g).
5. Valid temperature range assumed 0...60 degC (a typical DMTA isotherm range; the seed works at 20-37 degC).
"""

from __future__ import annotations

import numpy as np

from fmus.support.element import ViscoelasticSupport
from fmus.support.material import Material
from fmus.support.prony import PronySeries
from fmus.support.ring import RingGeometry
from fmus.support.temperature import WLFShift

T_REF = 298.15  # K, 25 degC: the seed's master-curve reference temperature (Fig. 6)
F_DESIGN = 10.0  # Hz, frequency at which the loss-factor levels are set
TAU = 10.0 ** (np.arange(-12, 3) / 2.0)  # s, 1e-6 ... 10 s, two terms per decade (smooth loss factor)
SLOPE = 0.3  # spectrum E_n ~ tau_n^-SLOPE
T_RANGE = (273.15, 333.15)  # K, 0...60 degC


def gent_modulus(shore_a: float) -> float:
    """Young's modulus [Pa] from Shore A hardness, Gent's relation."""
    return 1e6 * 0.0981 * (56.0 + 7.66 * shore_a) / (0.137505 * (254.0 - 2.54 * shore_a))


def _shape(omega: float) -> tuple[float, float]:
    """Storage and loss contributions (P, Q) of the unit-scaled spectrum at ``omega`` [rad/s]."""
    unit = PronySeries(0.0, TAU**-SLOPE, TAU)
    return float(unit.storage_modulus(omega)), float(unit.loss_modulus(omega))


def series_with_e0(e0: float, eta: float) -> PronySeries:
    """Spectrum on ``TAU`` with equilibrium modulus ``e0`` [Pa] and loss factor ``eta`` at F_DESIGN."""
    p, q = _shape(2 * np.pi * F_DESIGN)
    c = eta * e0 / (q - eta * p)  # from c q = eta (e0 + c p)
    return PronySeries(e0, c * TAU**-SLOPE, TAU)


def series_with_storage(storage: float, eta: float) -> PronySeries:
    """Spectrum on ``TAU`` with E'(F_DESIGN) = ``storage`` [Pa] and loss factor ``eta`` there."""
    p, q = _shape(2 * np.pi * F_DESIGN)
    c = eta * storage / q
    return PronySeries(storage - c * p, c * TAU**-SLOPE, TAU)


def materials() -> dict[str, Material]:
    """The example materials by name: ``butyl_shore_a40``, ``elastomer_shore_a20``."""
    w = 2 * np.pi * F_DESIGN
    manufacturer_a40 = series_with_e0(gent_modulus(40.0), 0.40)
    measured_a40 = series_with_storage(1.5 * float(manufacturer_a40.storage_modulus(w)), 0.7 * 0.40)
    a20 = series_with_e0(gent_modulus(20.0), 0.35)
    tg_a20 = 213.15
    c1g, c2g = 17.44, 51.6
    return {
        "butyl_shore_a40": Material(
            name="butyl_shore_a40",
            prony=measured_a40,
            shift=WLFShift(8.61, 200.4, T_REF),
            glass_transition_temperature=205.0,
            use_kinetic_factor=True,
            temperature_range=T_RANGE,
            description="Shore A40 butyl rubber, lower damper of the seed 000 optimum (Table 3); stands for "
            "the seed's own DMTA measurement",
            source="ASSUMED (seed gives no coefficients): manufacturer-type curve E0 = Gent(A40) = 1.70 MPa, "
            "eta(10 Hz, 25 degC) = 0.40, then x1.5 storage modulus and x0.7 loss factor at 10 Hz per the "
            "seed's measured-vs-manufacturer statement; WLF constants of polyisobutylene (Ferry Table "
            "11-II). See make_materials.py",
        ),
        "elastomer_shore_a20": Material(
            name="elastomer_shore_a20",
            prony=a20,
            shift=WLFShift(c1g * c2g / (c2g + T_REF - tg_a20), c2g + T_REF - tg_a20, T_REF),
            glass_transition_temperature=tg_a20,
            use_kinetic_factor=True,
            temperature_range=T_RANGE,
            description="Shore A20 soft elastomer, upper damper of the seed 000 optimum (Table 3); stands "
            "for manufacturer data",
            source="ASSUMED (seed gives no coefficients): E0 = Gent(A20) = 0.73 MPa, eta(10 Hz, 25 degC) = "
            "0.35, universal WLF constants at an assumed T_g = -60 degC. See make_materials.py",
        ),
    }


def butyl_shore_a40() -> Material:
    """Shore A40 butyl (seed 000 lower damper), ASSUMED values, see module docstring."""
    return materials()["butyl_shore_a40"]


def elastomer_shore_a20() -> Material:
    """Shore A20 elastomer (seed 000 upper damper), ASSUMED values, see module docstring."""
    return materials()["elastomer_shore_a20"]


# Seed 000, Table 1 (ring diameters) and Table 3 (optimum heights, positions, materials), SI.
RING_OUTER_DIAMETER = 0.036  # m
RING_INNER_DIAMETER = 0.023  # m


def seed_optimum_supports() -> dict[str, tuple[ViscoelasticSupport, float]]:
    """The two dampers of the seed 000 optimum (Table 3) with the example materials.

    Returns
    -------
    dict
        ``{"upper": (support, z), "lower": (support, z)}`` with ``z`` the axial position relative to the
        stator centre of mass [m]: upper Shore A20, h = 10 mm at -32 mm; lower Shore A40, h = 5 mm at -97 mm.
    """

    def ring(height):
        return RingGeometry.from_values(RING_OUTER_DIAMETER, RING_INNER_DIAMETER, height)

    return {
        "upper": (ViscoelasticSupport(elastomer_shore_a20(), ring(0.010)), -0.032),
        "lower": (ViscoelasticSupport(butyl_shore_a40(), ring(0.005)), -0.097),
    }
