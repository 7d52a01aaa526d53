"""Fit a thermo-viscoelastic material (Prony series + shift law) to DMTA isotherms.

Model of every measured point ``(T_i, w_i)``::

    E*(w_i, T_i) = k_T(T_i) [E0 + sum_n E_n (i w_i a_T(T_i) tau_n) / (1 + i w_i a_T(T_i) tau_n)]

with ``k_T`` the kinetic factor of seed eq. 7 (known, not fitted) and ``a_T`` a WLF or Arrhenius law.
Unknowns: the shift-law constants (``c1, c2`` or ``E_a``) and the moduli ``E0, E_n >= 0`` on a fixed,
log-spaced grid of relaxation times (or on a grid the caller gives).

Method (variable projection): for given shift constants the model is linear in the moduli, so the moduli
are the non-negative least-squares solution (``scipy.optimize.nnls``) of the relative residuals
``E'_model/E'_data - 1`` and ``E''_model/E''_data - 1``; the outer problem over the 1-2 shift constants is
solved by ``scipy.optimize.least_squares`` (bounded trust region) from a few starting points (the
"universal" WLF constants moved to the reference temperature, and two typical elastomer sets), keeping the
best. The seed (Marth et al.) used a genetic algorithm on the same least-squares objective.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, nnls

from fmus.errors import DefinitionError
from fmus.support.isotherms import Isotherms
from fmus.support.material import Material
from fmus.support.prony import PronySeries
from fmus.support.temperature import ArrheniusShift, WLFShift, kinetic_factor

UNIVERSAL_WLF = (17.44, 51.6)  # c1g [-], c2g [K] at T_g (Williams, Landel & Ferry 1955)


@dataclass(frozen=True)
class MaterialFit:
    """Result of :func:`fit_material`.

    Attributes
    ----------
    material : Material
        Fitted material (terms with zero modulus dropped).
    data : Isotherms
        The data fitted.
    isotherm_temperatures : (m,) ndarray
        [K].
    log10_shift : (m,) ndarray
        Fitted ``log10 a_T`` of each isotherm (the free values with ``law="free"``).
    rms_storage_error, rms_loss_factor_error : float
        Root-mean-square relative error of E' and of eta over all points [-].
    max_storage_error, max_loss_factor_error : float
        Largest absolute relative error [-]. All errors are those of the material (with its shift law).
    law_log10_shift_rms : float
        With ``law="free"``: rms misfit of the WLF law written to the material through the free shifts
        [log10 units]; 0 otherwise.
    """

    material: Material
    data: Isotherms
    isotherm_temperatures: np.ndarray
    log10_shift: np.ndarray
    rms_storage_error: float
    rms_loss_factor_error: float
    max_storage_error: float
    max_loss_factor_error: float
    law_log10_shift_rms: float = 0.0

    def summary_dict(self) -> dict:
        """JSON-ready summary (used by the CLI and written to the material file's ``[fit]`` table)."""
        return {
            "points": int(self.data.temperature.size),
            "isotherm_temperatures_c": [float(t - 273.15) for t in self.isotherm_temperatures],
            "log10_shift": [float(s) for s in self.log10_shift],
            "rms_storage_error_pct": 100 * self.rms_storage_error,
            "rms_loss_factor_error_pct": 100 * self.rms_loss_factor_error,
            "max_storage_error_pct": 100 * self.max_storage_error,
            "max_loss_factor_error_pct": 100 * self.max_loss_factor_error,
            "law_log10_shift_rms": self.law_log10_shift_rms,
            "source": self.data.source,
        }


@dataclass(frozen=True)
class IsothermShifts:
    """Free shift factors, one per isotherm (no law): ``log10 a_T`` looked up at the isotherm temperatures.

    Attributes
    ----------
    temperatures : (m,) ndarray
        Isotherm temperatures [K], ascending.
    values : (m,) ndarray
        ``log10 a_T`` [-] at them (0 at the reference isotherm).
    """

    temperatures: np.ndarray
    values: np.ndarray

    def log10_shift(self, temperature) -> np.ndarray:
        """``log10 a_T`` at isotherm temperatures; NaN elsewhere (there is no law to evaluate)."""
        t = np.asarray(temperature, dtype=float)
        i = np.clip(np.searchsorted(self.temperatures, t), 0, self.temperatures.size - 1)
        return np.where(np.abs(self.temperatures[i] - t) < 1e-9, self.values[i], np.nan)

    def shift_factor(self, temperature) -> np.ndarray:
        return 10.0 ** self.log10_shift(temperature)


def _wlf_bounds_and_starts(t_ref, t_min, t_g):
    c2_low = max(1.0, t_ref - t_min + 5.0)  # keep C2 + T - T_ref > 0 on all data
    lower, upper = np.array([0.5, c2_low]), np.array([60.0, 3000.0])
    starts = [(8.86, 101.6), (8.6, 200.0)]
    if t_g is not None:
        c1g, c2g = UNIVERSAL_WLF
        starts.insert(0, (c1g * c2g / (c2g + t_ref - t_g), c2g + t_ref - t_g))
    return lower, upper, [np.clip(np.array(s, float), lower * 1.0001, upper * 0.9999) for s in starts]


def fit_wlf_to_shifts(
    temperatures,
    log10_shift,
    *,
    reference_temperature: float,
    glass_transition_temperature: float | None = None,
) -> tuple[WLFShift, float]:
    """Least-squares WLF law through per-isotherm shifts.

    Parameters
    ----------
    temperatures : (m,) array_like
        [K].
    log10_shift : (m,) array_like
        ``log10 a_T`` [-].
    reference_temperature : float, keyword-only
        [K].
    glass_transition_temperature : float, keyword-only
        [K], used only for a starting point.

    Returns
    -------
    (WLFShift, rms) with ``rms`` the root-mean-square misfit in ``log10 a_T``.
    """
    t, s = np.asarray(temperatures, float), np.asarray(log10_shift, float)
    lower, upper, starts = _wlf_bounds_and_starts(
        reference_temperature, float(t.min()), glass_transition_temperature
    )
    best = None
    for p0 in starts:
        sol = least_squares(
            lambda p: WLFShift(p[0], p[1], reference_temperature).log10_shift(t) - s,
            p0,
            bounds=(lower, upper),
            x_scale=np.abs(p0),
            xtol=1e-14,
            ftol=1e-14,
            gtol=1e-14,
        )
        if best is None or sol.cost < best.cost:
            best = sol
    return WLFShift(best.x[0], best.x[1], reference_temperature), float(np.sqrt(2 * best.cost / t.size))


class _Problem:
    """Design matrices and the inner NNLS of the variable-projection fit."""

    def __init__(self, data: Isotherms, tau: np.ndarray, k_t: np.ndarray, make_shift):
        self.data, self.tau, self.make_shift = data, tau, make_shift
        self.scale = float(np.median(data.storage_modulus))  # moduli solved in units of the data level
        self.w_s = k_t * self.scale / data.storage_modulus  # (n,) row weights
        self.w_l = k_t * self.scale / data.loss_modulus
        self.n_fail = 2 * data.temperature.size

    def matrix(self, p) -> np.ndarray | None:
        log_a = self.make_shift(p).log10_shift(self.data.temperature)
        if not np.all(np.isfinite(log_a)):
            return None
        x = (self.data.omega * 10.0**log_a)[:, None] * self.tau[None, :]
        den = 1.0 + x * x
        storage = np.hstack([np.ones((x.shape[0], 1)), x * x / den]) * self.w_s[:, None]
        loss = np.hstack([np.zeros((x.shape[0], 1)), x / den]) * self.w_l[:, None]
        return np.vstack([storage, loss])

    def solve(self, p):
        a = self.matrix(p)
        if a is None:
            return None, np.full(self.n_fail, 1e3)
        theta, _ = nnls(a, np.ones(a.shape[0]), maxiter=50 * a.shape[1])
        return theta, a @ theta - 1.0

    def residual(self, p) -> np.ndarray:
        return self.solve(p)[1]


def _polish(data, k_t, make_shift, moduli, tau, p, lower, upper):
    grid_span = (tau.min(), tau.max())  # times stay within the grid: data say nothing outside it
    """Joint bounded fit of ``log E0, log E_n, log tau_n`` and the shift constants from a grid solution."""
    keep = moduli[1:] > 0
    tau, e_n = tau[keep], moduli[1:][keep]
    e0 = max(moduli[0], 1e-6 * moduli.max())  # log parametrization needs a positive start
    scale = float(np.median(data.storage_modulus))
    log_tau_lo, log_tau_hi = np.log10(grid_span[0]), np.log10(grid_span[1])
    n = tau.size

    def unpack(z):
        return 10.0 ** z[0], 10.0 ** z[1 : n + 1], 10.0 ** z[n + 1 : 2 * n + 1], z[2 * n + 1 :]

    def residual(z):
        e0_, en_, tn_, p_ = unpack(z)
        log_a = make_shift(p_).log10_shift(data.temperature)
        if not np.all(np.isfinite(log_a)):
            return np.full(2 * data.temperature.size, 1e3)
        x = (data.omega * 10.0**log_a)[:, None] * tn_[None, :]
        den = 1.0 + x * x
        storage = k_t * scale * (e0_ + (x * x / den) @ en_)
        loss = k_t * scale * ((x / den) @ en_)
        return np.concatenate([storage / data.storage_modulus - 1.0, loss / data.loss_modulus - 1.0])

    z0 = np.concatenate([[np.log10(e0 / scale)], np.log10(e_n / scale), np.log10(tau), p])
    lo = np.concatenate([[-12.0], np.full(n, -12.0), np.full(n, log_tau_lo), lower])
    hi = np.concatenate([[6.0], np.full(n, 6.0), np.full(n, log_tau_hi), upper])
    z0 = np.clip(z0, lo + 1e-9, hi - 1e-9)
    sol = least_squares(residual, z0, bounds=(lo, hi), xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
    e0_, en_, tn_, p_ = unpack(sol.x)
    return np.concatenate([[e0_], en_]) * scale, tn_, p_


def default_relaxation_times(data: Isotherms, shifts, *, n_terms: int | None = None) -> np.ndarray:
    """Log-spaced relaxation times [s] covering the reduced frequencies of ``data`` under any of ``shifts``.

    The grid spans ``1/w_r,max`` to ``1/w_r,min`` widened by half a decade each side; ``n_terms`` defaults
    to one term per decade (at least 3).
    """
    lo, hi = np.inf, -np.inf
    for s in shifts:
        wr = data.omega * s.shift_factor(data.temperature)
        wr = wr[np.isfinite(wr)]
        lo, hi = min(lo, wr.min()), max(hi, wr.max())
    log_min, log_max = -np.log10(hi) - 0.5, -np.log10(lo) + 0.5
    if n_terms is None:
        n_terms = max(3, int(np.ceil(log_max - log_min)) + 1)
    return np.logspace(log_min, log_max, int(n_terms))


def fit_material(
    data: Isotherms,
    *,
    reference_temperature: float = 298.15,
    law: str = "wlf",
    glass_transition_temperature: float | None = None,
    use_kinetic_factor: bool = True,
    n_terms: int | None = None,
    relaxation_times=None,
    name: str = "fitted_material",
    description: str = "",
    polish: bool = True,
) -> MaterialFit:
    """Fit Prony moduli and shift-law constants to isotherms.

    Parameters
    ----------
    data : Isotherms
    reference_temperature : float, keyword-only
        ``T_ref`` [K] of the master curve.
    law : {"wlf", "arrhenius", "free"}, keyword-only
        ``free``: one shift factor per isotherm (the one at ``reference_temperature`` fixed to 1, so an
        isotherm must lie there), then a WLF law fitted through them for the material; use it to check
        whether a law fits the data at all.
    glass_transition_temperature : float, keyword-only
        ``T_g`` [K]; required when ``use_kinetic_factor`` (the factor ``T/T_ref`` applies above it).
    use_kinetic_factor : bool, keyword-only
    n_terms : int, keyword-only
        Number of Maxwell terms of the automatic log-spaced grid (default one per decade).
    relaxation_times : (N,) array_like, keyword-only
        Use this grid [s] instead (e.g. the truth's, when testing parameter recovery).
    name, description : str, keyword-only
        Stored in the material.
    polish : bool, keyword-only
        With the automatic grid, finish by a joint fit of moduli, relaxation times and shift constants
        (all bounded: times within the grid's span) from the fixed-grid solution; it removes the ripple a
        fixed grid leaves when the material has few dominant relaxation times.

    Returns
    -------
    MaterialFit
    """
    law = law.lower()
    if law not in ("wlf", "arrhenius", "free"):
        raise DefinitionError(
            None, "law", f"unknown shift law {law!r}; expected 'wlf', 'arrhenius' or 'free'"
        )
    if use_kinetic_factor and glass_transition_temperature is None:
        raise DefinitionError(
            None, "glass_transition_temperature", "required when the kinetic factor (seed eq. 7) is used"
        )
    t_g = float(glass_transition_temperature) if glass_transition_temperature is not None else 0.0
    if use_kinetic_factor and t_g <= 0:
        raise DefinitionError(None, "glass_transition_temperature", f"must be > 0 K, got {t_g:g}")
    if data.temperatures.size < 2:
        raise DefinitionError(
            data.source, "temperature_c", "need isotherms at two or more temperatures to fit a shift law"
        )
    t_ref = float(reference_temperature)
    t_min = float(data.temperature.min())
    k_t = (
        kinetic_factor(data.temperature, t_ref, t_g) if use_kinetic_factor else np.ones(data.temperature.size)
    )

    temps = data.temperatures
    t_g_start = glass_transition_temperature
    if law == "wlf":
        lower, upper, starts = _wlf_bounds_and_starts(t_ref, t_min, t_g_start)

        def make_shift(p):
            return WLFShift(p[0], p[1], t_ref)
    elif law == "arrhenius":
        lower, upper = np.array([0.01]), np.array([20.0])  # E_a / 1e5 J/mol
        starts = [np.array([0.5]), np.array([1.0]), np.array([2.0])]

        def make_shift(p):
            return ArrheniusShift(p[0] * 1e5, t_ref)
    else:
        i_ref = int(np.argmin(np.abs(temps - t_ref)))
        if abs(temps[i_ref] - t_ref) > 1e-6:
            raise DefinitionError(
                data.source,
                "reference_temperature",
                f"free shifts need an isotherm at the reference temperature "
                f"{t_ref - 273.15:g} degC; isotherms at "
                f"{', '.join(f'{t - 273.15:g}' for t in temps)} degC",
            )
        others = np.delete(np.arange(temps.size), i_ref)
        _, _, wlf_starts = _wlf_bounds_and_starts(t_ref, t_min, t_g_start)
        lower, upper = np.full(others.size, -20.0), np.full(others.size, 20.0)
        starts = [
            np.clip(WLFShift(c[0], c[1], t_ref).log10_shift(temps[others]), -19.9, 19.9) for c in wlf_starts
        ]

        def make_shift(p):
            values = np.zeros(temps.size)
            values[others] = p
            return IsothermShifts(temps, values)

    def outer(tau, p_starts):
        problem = _Problem(data, tau, k_t, make_shift)
        best = None
        for p0 in p_starts:
            sol = least_squares(
                problem.residual,
                p0,
                bounds=(lower, upper),
                x_scale=1.0 if law == "free" else np.abs(p0),
                xtol=1e-12,
                ftol=1e-12,
                gtol=1e-12,
                max_nfev=400,
            )
            if best is None or sol.cost < best.cost:
                best = sol
        theta, _ = problem.solve(best.x)
        return theta * problem.scale, best.x

    if relaxation_times is None:
        # pass 1 on a grid wide enough for every start; pass 2 on the grid the fitted shift actually needs
        tau = default_relaxation_times(data, [make_shift(s) for s in starts], n_terms=n_terms)
        _, p = outer(tau, starts)
        tau = default_relaxation_times(data, [make_shift(p)], n_terms=n_terms)
        moduli, p = outer(tau, [p])
        if polish:
            moduli, tau, p = _polish(data, k_t, make_shift, moduli, tau, p, lower, upper)
    else:
        tau = PronySeries.from_values(
            0.0, np.ones(len(relaxation_times)), relaxation_times, field="relaxation_times"
        ).relaxation_times
        moduli, p = outer(tau, starts)
    keep = moduli[1:] > 0
    order = np.argsort(tau[keep])
    prony = PronySeries.from_values(moduli[0], moduli[1:][keep][order], tau[keep][order], field="fit")
    log10_shift = np.asarray(make_shift(p).log10_shift(temps)) + 0.0  # + 0.0: no -0.0
    if law == "free":  # the material file needs a law: WLF through the free shifts
        shift, law_rms = fit_wlf_to_shifts(
            temps, log10_shift, reference_temperature=t_ref, glass_transition_temperature=t_g_start
        )
    else:
        shift, law_rms = make_shift(p), 0.0
    material = Material(
        name=name,
        prony=prony,
        shift=shift,
        glass_transition_temperature=glass_transition_temperature,
        use_kinetic_factor=use_kinetic_factor,
        temperature_range=(float(temps.min()), float(temps.max())),
        description=description,
        source=f"fitted by rotorcosim fit-material to {data.source}",
    )

    model = np.concatenate(
        [material.complex_modulus(data.omega[data.temperature == tk], tk, check=False) for tk in temps]
    )
    order = np.argsort(data.temperature, kind="stable")
    err_s = model.real / data.storage_modulus[order] - 1.0
    err_l = (model.imag / model.real) / data.loss_factor[order] - 1.0
    return MaterialFit(
        material=material,
        data=data,
        isotherm_temperatures=temps,
        log10_shift=log10_shift,
        law_log10_shift_rms=law_rms,
        rms_storage_error=float(np.sqrt(np.mean(err_s**2))),
        rms_loss_factor_error=float(np.sqrt(np.mean(err_l**2))),
        max_storage_error=float(np.max(np.abs(err_s))),
        max_loss_factor_error=float(np.max(np.abs(err_l))),
    )
