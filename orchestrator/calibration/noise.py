"""What the data can resolve: the noise floor of a measured FRF dataset.

The noise is described by the variance of each real component (real and imaginary part) of
``ln H_measured`` at every line, shape (n_f, n_ch). Three sources, in order of preference:

1. **Coherence and averages** (``averages`` in ``dataset.toml``): the H1 estimate from ``n`` averages with
   coherence ``g^2`` has a relative variance ``(1 - g^2) / (n g^2)`` (Bendat & Piersol, Random Data,
   eq. 9.73), i.e. ``(1 - g^2) / (2 n g^2)`` per real component of ``ln H``.
2. **A declared level** (``noise_relative`` in ``dataset.toml``, the RMS relative complex error ``|dH / H|``
   of a line): ``noise_relative^2 / 2`` per component, shaped by the coherence weights when there are
   coherences (lines of poor coherence are noisier), with that median. When both 1 and 2 are given they must
   agree within a factor :data:`CONSISTENCY_FACTOR` in level, otherwise the dataset is refused.
3. **Scatter between neighbouring lines** (neither given): the second difference of the coherence-weighted
   residual ``z_i = sqrt(w_i) ln(H_meas / H_model)`` along frequency removes what is smooth (a model error
   spans several lines) and keeps the line-to-line noise: for independent complex Gaussian noise of variance
   ``s^2`` per component, ``|z_(i-1) - 2 z_i + z_(i+1)|^2`` is exponential with mean ``12 s^2``, so the
   median gives ``s^2 = median / (12 ln 2)`` robustly against the few lines a sharp model error spoils.
   This estimate has finite precision: :attr:`NoiseFloor.dof` is its effective number of degrees of
   freedom, used by the F-tests of :mod:`.evidence` and :mod:`.verdict`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrator.calibration.residual import FrfData, Residual
from orchestrator.errors import DatasetError

CONSISTENCY_FACTOR = 3.0   # declared level vs coherence-and-averages level, both ways
# Beyond this RMS relative error per line, ln H is far from Gaussian (heavy tails: a line drowned in noise),
# so such lines are left out of the chi-square tests (they keep their small coherence weight in the fits).
MAX_RELATIVE_ERROR = 0.2
G2_MAX = 0.9999            # coherence cap (a coherence of exactly 1 would mean no noise at all)
# Effective degrees of freedom of the scatter estimate per real residual: the median of correlated second
# differences is far less efficient than a sum of squares (measured on complex white noise, 90 lines x 4
# channels, 2000 draws: mean 1.002 of the truth, relative standard deviation 0.091 = 1.7 / sqrt(n lines),
# i.e. 2 / 0.091^2 = 242 dof for 720 real residuals, 0.34 per real residual); 0.25 is the conservative side.
SCATTER_DOF_PER_POINT = 0.25


@dataclass(frozen=True)
class NoiseFloor:
    """The noise of a dataset, per line and channel.

    Attributes
    ----------
    variance : (n_f, n_ch) ndarray
        Variance of each real component of ``ln H_measured`` [1].
    source : str
        ``"averages"``, ``"declared"`` or ``"scatter"``.
    dof : float
        Degrees of freedom of the estimate (``inf`` when it is not estimated from the residual).
    description : str
        One line for the report.
    """

    variance: np.ndarray
    source: str
    dof: float
    description: str

    @property
    def resolved(self) -> np.ndarray:
        """(n_f, n_ch) bool: lines whose noise is small enough for the log residual to be near Gaussian
        (RMS relative error <= :data:`MAX_RELATIVE_ERROR`); the tests use only these. Lines of poor coherence
        (a time series above the loop's bandwidth, where the response drowns in the noise) say nothing."""
        return 2.0 * self.variance <= MAX_RELATIVE_ERROR ** 2

    def chi2(self, log_ratio: np.ndarray, mask: np.ndarray | None = None) -> float:
        """``sum |ln R|^2 / variance`` over the resolved lines in ``mask`` (2 degrees of freedom per line)."""
        use = self.resolved if mask is None else (self.resolved & mask)
        return float(np.sum(np.abs(log_ratio[use]) ** 2 / self.variance[use]))

    def data_dof(self, mask: np.ndarray | None = None) -> int:
        """Real degrees of freedom of :meth:`chi2` over ``mask``."""
        use = self.resolved if mask is None else (self.resolved & mask)
        return 2 * int(np.count_nonzero(use))

    def error(self, data: FrfData) -> float:
        """The error metric (:mod:`.residual`) that pure noise of this floor would give."""
        w = data.weights()
        return float(np.sqrt(np.mean(w * 2.0 * self.variance)))


def _h1_variance(coherence: np.ndarray, averages: int) -> np.ndarray:
    g2 = np.clip(coherence, 1e-6, G2_MAX)
    return (1.0 - g2) / (2.0 * averages * g2)


def _shape(data: FrfData) -> np.ndarray:
    """Relative variance of each line from the coherence weights (all ones without coherence)."""
    return 1.0 / data.weights()


def from_dataset(data: FrfData, *, averages: int | None, noise_relative: float | None,
                 file: str = "dataset.toml") -> NoiseFloor | None:
    """The floor the dataset declares (sources 1 and 2), or None when it declares none.

    Raises
    ------
    DatasetError
        ``noise_relative`` contradicts the coherence and averages by more than :data:`CONSISTENCY_FACTOR`,
        or ``averages`` is given without any coherence.
    """
    has_coherence = bool(np.any(data.coherence < 1.0))
    if averages is not None and not has_coherence:
        raise DatasetError(f"{file}: experiment.averages: given, but no channel has a coherence column; "
                           "the noise floor from averages needs the coherence")
    var_avg = _h1_variance(data.coherence, averages) if averages is not None else None
    if noise_relative is not None:
        shape = _shape(data)
        var_decl = 0.5 * noise_relative ** 2 * shape / np.median(shape)
        if var_avg is not None:
            implied = float(np.sqrt(2.0 * np.median(var_avg)))
            ratio = noise_relative / implied
            if not 1.0 / CONSISTENCY_FACTOR <= ratio <= CONSISTENCY_FACTOR:
                raise DatasetError(
                    f"{file}: experiment.noise_relative: {noise_relative:g} contradicts the coherence (median "
                    f"{np.median(data.coherence):.4g} with {averages} averages implies {implied:.3g})")
            return NoiseFloor(var_avg, "averages", np.inf,
                              f"coherence with {averages} averages (RMS relative error {implied:.3g}, "
                              f"consistent with the declared {noise_relative:g})")
        return NoiseFloor(var_decl, "declared", np.inf,
                          f"declared in the dataset: RMS relative error {noise_relative:g} per line")
    if var_avg is not None:
        implied = float(np.sqrt(2.0 * np.median(var_avg)))
        return NoiseFloor(var_avg, "averages", np.inf,
                          f"coherence with {averages} averages (median RMS relative error {implied:.3g})")
    return None


def from_scatter(res: Residual) -> NoiseFloor:
    """The floor estimated from the scatter between neighbouring lines of ``res`` (source 3)."""
    z = np.sqrt(res.weights) * res.log_ratio
    if z.shape[0] < 5:
        raise DatasetError("noise floor: the scatter between lines needs at least 5 frequencies per channel")
    d = z[:-2] - 2.0 * z[1:-1] + z[2:]
    s2 = float(np.median(np.abs(d) ** 2) / (12.0 * np.log(2.0)))
    s2 = max(s2, 1e-30)
    variance = s2 / res.weights
    rel = float(np.sqrt(2.0 * s2))
    dof = SCATTER_DOF_PER_POINT * 2 * z.size
    return NoiseFloor(variance, "scatter", dof,
                      f"estimated from the scatter between neighbouring lines (RMS relative error {rel:.3g} at "
                      "the mean coherence weight; no noise level or averages in the dataset)")
