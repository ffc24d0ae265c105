"""Estimates with confidence intervals, and the least-squares fit behind them.

Every fit here is nonlinear least squares (:func:`scipy.optimize.least_squares`) on
residuals ``r(theta)`` between a log and a model's response. Near the optimum the
covariance of the estimate is ``cov = s^2 (J^T J)^-1`` with ``J`` the Jacobian of the
residuals and ``s^2 = sum(r^2) / (n - p)``; the interval is ``theta +/- t sqrt(diag(cov))``
with ``t`` the Student quantile (:mod:`scipy.stats`) for ``n - p`` degrees of freedom.
This holds for independent, equal-variance residuals (white sensor noise) and a model
that can represent the data; a biased model gives intervals that are too narrow.
Parameters that must be positive are fitted as logarithms, so their intervals stay
positive (and are asymmetric).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Estimate", "IdentificationError", "LeastSquaresFit", "fit_least_squares", "DEFAULT_CONFIDENCE",
           "MAX_RELATIVE_HALF_WIDTH"]

#: Confidence level of every interval unless told otherwise.
DEFAULT_CONFIDENCE = 0.95
#: An estimate whose interval's half-width exceeds this share of its value is refused:
#: the log does not determine it.
MAX_RELATIVE_HALF_WIDTH = 1.0


class IdentificationError(ValueError):
    """A parameter that the log cannot determine (too short, too little excitation, a
    rank-deficient Jacobian, an interval wider than the value); the message says which
    and why."""


@dataclass(frozen=True)
class Estimate:
    """A fitted value with its confidence interval.

    Parameters
    ----------
    value : the estimate, in ``unit``.
    lower, upper : the confidence interval, ``lower <= value <= upper``.
    unit : SI unit of the value ("-" for a dimensionless one).
    confidence : the interval's confidence level, in (0, 1).
    """

    value: float
    lower: float
    upper: float
    unit: str = "-"
    confidence: float = DEFAULT_CONFIDENCE

    def __post_init__(self):
        for name in ("value", "lower", "upper", "confidence"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if not (self.lower <= self.value <= self.upper):
            raise ValueError(f"estimate interval [{self.lower!r}, {self.upper!r}] must hold the value {self.value!r}")

    def covers(self, x: float) -> bool:
        """Whether ``x`` lies in the interval."""
        return self.lower <= x <= self.upper

    @property
    def relative_half_width(self) -> float:
        """Half the interval's width over abs(value) (inf at value 0)."""
        half = 0.5 * (self.upper - self.lower)
        return half / abs(self.value) if self.value != 0.0 else math.inf

    def scaled(self, factor: float, unit: str | None = None) -> Estimate:
        """The estimate times a known positive ``factor`` (interval scaled with it)."""
        if not factor > 0.0:
            raise ValueError(f"factor must be > 0, got {factor!r}")
        return Estimate(self.value * factor, self.lower * factor, self.upper * factor,
                        self.unit if unit is None else unit, self.confidence)

    def widened(self, lower: float, upper: float) -> Estimate:
        """An estimate with the same value and an interval that also holds ``[lower, upper]``."""
        return Estimate(self.value, min(self.lower, lower), max(self.upper, upper), self.unit, self.confidence)

    def to_dict(self) -> dict:
        """``{"value", "lower", "upper", "unit", "confidence"}`` for JSON."""
        return {"value": self.value, "lower": self.lower, "upper": self.upper, "unit": self.unit,
                "confidence": self.confidence}


@dataclass(frozen=True)
class LeastSquaresFit:
    """What :func:`fit_least_squares` found.

    Attributes
    ----------
    x : the fitted parameter vector (log-parameters where the caller fits logs).
    cov : its covariance, s^2 (J^T J)^-1.
    half_width : t-quantile times the standard deviations, one per parameter.
    rms_residual : sqrt(mean(r^2)) at the optimum, in the residual's unit.
    dof : degrees of freedom n - p.
    nfev : residual evaluations used.
    """

    x: np.ndarray
    cov: np.ndarray
    half_width: np.ndarray
    rms_residual: float
    dof: int
    nfev: int

    def positive(self, j: int, unit: str, confidence: float, scale: float = 1.0) -> Estimate:
        """Parameter ``j`` fitted as a logarithm, as a positive :class:`Estimate` (times ``scale``)."""
        x, h = self.x[j], self.half_width[j]

        def exp(a):  # an interval too wide for a float is infinite (and refused by check_determined)
            return math.exp(a) if a < 700.0 else math.inf

        return Estimate(scale * exp(x), scale * exp(x - h), scale * exp(x + h), unit, confidence)

    def linear(self, j: int, unit: str, confidence: float) -> Estimate:
        """Parameter ``j`` fitted as is, as an :class:`Estimate`."""
        x, h = self.x[j], self.half_width[j]
        return Estimate(x, x - h, x + h, unit, confidence)


def fit_least_squares(residual, x0, names, *, source: str, confidence: float = DEFAULT_CONFIDENCE,
                      max_nfev: int | None = None, diff_step=None, x_scale=1.0) -> LeastSquaresFit:
    """Minimise ``sum(residual(x)^2)`` and give the interval of every parameter.

    Parameters
    ----------
    residual : callable of the parameter vector returning the 1-D residual vector.
    x0 : starting point.
    names : one name per parameter, used in errors.
    source : what is being fitted (the log's file), used in errors.
    confidence : the intervals' confidence level, in (0, 1).
    max_nfev, diff_step, x_scale : passed to :func:`scipy.optimize.least_squares`.

    Returns
    -------
    LeastSquaresFit

    Raises
    ------
    IdentificationError
        If there are no more residuals than parameters, or the Jacobian at the optimum
        is rank-deficient (a parameter, or a combination of them, that the log does not
        move), naming the parameter that dominates the weakest direction.
    """
    from scipy import optimize, stats

    x0 = np.asarray(x0, float)
    p = x0.size
    sol = optimize.least_squares(residual, x0, method="trf", max_nfev=max_nfev, diff_step=diff_step,
                                 x_scale=x_scale)
    r = np.asarray(sol.fun, float)
    n = r.size
    if n <= p:
        raise IdentificationError(f"{source}: {n} residuals cannot determine {p} parameters ({', '.join(names)})")
    J = np.asarray(sol.jac, float)
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    if sv[0] == 0.0 or sv[-1] <= sv[0] * 1e-10:
        weak = names[int(np.argmax(np.abs(vt[-1])))]
        raise IdentificationError(f"{source}: the log does not determine {weak} (rank-deficient Jacobian, "
                                  f"singular values {sv[0]:.3g} ... {sv[-1]:.3g}); excite the plant more or "
                                  f"log longer")
    dof = n - p
    s2 = float(r @ r) / dof
    cov = s2 * (vt.T / sv**2) @ vt
    t = float(stats.t.ppf(0.5 + 0.5 * confidence, dof))
    return LeastSquaresFit(np.asarray(sol.x, float), cov, t * np.sqrt(np.diag(cov)), math.sqrt(float(r @ r) / n),
                           dof, int(sol.nfev))


def check_determined(est: Estimate, name: str, source: str) -> Estimate:
    """``est`` unless its interval is wider than :data:`MAX_RELATIVE_HALF_WIDTH` of its value.

    Parameters
    ----------
    est : the estimate.
    name : its name, for the error.
    source : the log, for the error.

    Returns
    -------
    Estimate
        ``est`` itself.

    Raises
    ------
    IdentificationError
        If the interval's half-width exceeds the value times :data:`MAX_RELATIVE_HALF_WIDTH`.
    """
    if not math.isfinite(est.lower) or not math.isfinite(est.upper) \
            or est.relative_half_width > MAX_RELATIVE_HALF_WIDTH:
        raise IdentificationError(f"{source}: the log does not determine {name}: estimate {est.value:.4g} {est.unit} "
                                  f"with a {100 * est.confidence:.0f} % interval [{est.lower:.4g}, {est.upper:.4g}] "
                                  f"(half-width over {100 * MAX_RELATIVE_HALF_WIDTH:.0f} % of the value); excite "
                                  f"the plant more or log longer")
    return est
