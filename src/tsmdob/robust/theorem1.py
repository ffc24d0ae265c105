"""Theorem 1 (Shim and Jo) decided over a whole uncertainty set, and tau*.

Verdicts: (1a) the nominal loop P_n C/(1 + P_n C) is stable; (1b) every plant in the
set is minimum phase (Kharitonov on the numerator box); (2) p_f (16b) is Hurwitz for
the whole range of the high-frequency gain ratio (an exact segment, since p_f is
affine in it); and, at a given tau, delta(s; tau) (15) is Hurwitz for every plant in
the coefficient box (delta is affine in the plant's coefficients, so the Edge Theorem
applies). The box of independent coefficients contains the physical set: a
certificate over it holds for every physical plant, a refutation names a plant of
the box, which the caller may check for physical realisability.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from ..control.loop import delta_parts, tf_polys
from ..control.qfilter import QFilter
from .polynomials import interval_is_hurwitz, is_hurwitz, polytope_is_hurwitz, segment_is_hurwitz
from .uncertainty import Assumption1, CoefficientUncertainty

__all__ = ["Theorem1Report", "check_theorem1", "RobustVerdict", "robustly_stable", "TauStar",
           "tau_star", "design_q_filter", "qfilter_admissible"]


def qfilter_admissible(Q: QFilter, nu: int) -> tuple[bool, str]:
    """Is the Q-filter admissible for a plant of relative degree nu? Eq. (13) needs nu_q >= nu.

    Parameters
    ----------
    Q : QFilter
        The Q-filter of (13).
    nu : int
        The plant's relative degree nu of (10).

    Returns
    -------
    ok : bool
        True if nu_q >= nu, so that P_n^-1 Q is proper.
    message : str
        Why not (empty if ``ok``).
    """
    if Q.relative_degree < nu:
        return False, (f"Q's relative degree {Q.relative_degree} is below the plant's {nu}: "
                       "P_n^-1 Q is improper, the DOB cannot be built")
    return True, ""


@dataclass(frozen=True)
class Theorem1Report:
    """The conditions of Theorem 1 over an uncertainty set, each with the numbers behind it.

    Attributes
    ----------
    assumption1 : Assumption1
        The checks of Assumption 1 (eq. (10)) on the coefficient box.
    nominal_stable : bool
        (1a): D_n D_C + N_n N_C, the nominal loop P_n C/(1 + P_n C), is Hurwitz.
    nominal_poles : numpy.ndarray
        The roots of D_n D_C + N_n N_C, rad/s.
    minimum_phase : bool
        (1b): every numerator N of the box is Hurwitz (so p_s of (16a) is, with (1a)).
    numerator_degree : int
        deg N = n - nu.
    fast_polynomial_stable : bool
        (2): p_f(s) of (16b) is Hurwitz over the whole range of the high-frequency gain ratio.
    gain_ratio_range : tuple of float
        (lower, upper) of lim_{s->inf} P(s)/P_n(s) over the box.
    p_f_lower, p_f_upper : numpy.ndarray
        p_f of (16b) at the two ends of that range, highest power first.
    q_admissible : bool
        The Q-filter's relative degree nu_q >= nu, eq. (13).
    q_message : str
        Why the Q-filter is not admissible (empty if it is).
    """
    assumption1: Assumption1
    nominal_stable: bool
    nominal_poles: np.ndarray
    minimum_phase: bool
    numerator_degree: int
    fast_polynomial_stable: bool
    gain_ratio_range: tuple[float, float]
    p_f_lower: np.ndarray
    p_f_upper: np.ndarray
    q_admissible: bool
    q_message: str = ""

    @property
    def conditions_hold(self) -> bool:
        """True if Assumption 1, (1a), (1b), (2) and the Q-filter's relative degree all hold: some tau* > 0 exists."""
        return (self.assumption1.ok and self.nominal_stable and self.minimum_phase
                and self.fast_polynomial_stable and self.q_admissible)


def _pad_add(a, b):
    n = max(len(a), len(b))
    return np.concatenate([np.zeros(n - len(a)), a]) + np.concatenate([np.zeros(n - len(b)), b])


def check_theorem1(unc: CoefficientUncertainty, Pn: control.TransferFunction,
                   C: control.TransferFunction, Q: QFilter) -> Theorem1Report:
    """Check the conditions of Theorem 1 for the DOB loop of Figure 2 over a coefficient box.

    Parameters
    ----------
    unc : CoefficientUncertainty
        The set of plants P = N/D of Assumption 1, eq. (10).
    Pn : control.TransferFunction
        The nominal model P_n(s), eq. (9).
    C : control.TransferFunction
        The outer controller C(s), e.g. the PI of eq. (18).
    Q : QFilter
        The Q-filter Q(s; tau) of eq. (13).

    Returns
    -------
    Theorem1Report
        Each condition with the numbers behind it; ``conditions_hold`` is the verdict.
        Theorem 1 then guarantees robust stability for 0 < tau <= tau*, with tau*
        from :func:`tau_star`.

    Examples
    --------
    >>> from tsmdob.control import QFilter, first_order_plant, pi_controller
    >>> from tsmdob.params import load_preset
    >>> from tsmdob.robust import first_order_uncertainty
    >>> real, nom = load_preset("lee2025-real"), load_preset("lee2025-nominal")
    >>> unc = first_order_uncertainty(real, nom, margin=0.1)
    >>> rep = check_theorem1(unc, first_order_plant(nom), pi_controller(0.1, 1000.0), QFilter.first_order(1e-3))
    >>> rep.conditions_hold
    True
    """
    a1 = unc.assumption1()
    Nn, Dn = tf_polys(Pn)
    NC, DC = tf_polys(C)
    char = _pad_add(np.polymul(Dn, DC), np.polymul(Nn, NC))
    nominal_ok = is_hurwitz(char)
    # (1b): roots of N in the open left half plane for every numerator in the box
    nlo, nhi = np.array(unc.num_lower), np.array(unc.num_upper)
    if nlo.size == 1:
        min_phase = not (nlo[0] <= 0.0 <= nhi[0])
    else:
        min_phase = a1.leading_numerator_ok and interval_is_hurwitz(nlo, nhi)
    g_lo, g_hi = unc.gain_ratio_bounds(Pn)
    NQ, DQ = Q.polynomials(1.0)
    pf_lo = _pad_add(DQ, (g_lo - 1.0) * NQ)
    pf_hi = _pad_add(DQ, (g_hi - 1.0) * NQ)
    fast_ok = bool(segment_is_hurwitz(pf_lo, pf_hi).ok) if g_lo > 0 or g_hi < 0 else False
    q_ok, q_msg = qfilter_admissible(Q, a1.nu)
    return Theorem1Report(a1, bool(nominal_ok), np.roots(char), bool(min_phase), nlo.size - 1,
                          fast_ok, (g_lo, g_hi), pf_lo, pf_hi, q_ok, q_msg)


@dataclass(frozen=True)
class RobustVerdict:
    """Is delta(s; tau) Hurwitz for every plant of the box? With a counterexample plant."""

    ok: bool
    tau_s: float
    edges_tested: int
    counterexample: control.TransferFunction | None = field(default=None, compare=False)
    counterexample_delta: np.ndarray | None = field(default=None, compare=False)

    def __bool__(self):
        return self.ok


def robustly_stable(unc: CoefficientUncertainty, Pn, C, Q: QFilter, tau_s: float) -> RobustVerdict:
    """Is delta(s; tau) of (15) Hurwitz for every plant of the coefficient box?

    delta = N X + D Y is affine in the plant's coefficients, so the Edge Theorem decides it
    exactly (:func:`~tsmdob.robust.polynomials.polytope_is_hurwitz`).

    Parameters
    ----------
    unc : CoefficientUncertainty
        The box of plants P = N/D of Assumption 1, eq. (10).
    Pn : control.TransferFunction
        The nominal model P_n(s), eq. (9).
    C : control.TransferFunction
        The outer controller C(s), e.g. the PI of (18).
    Q : QFilter
        The Q-filter of (13).
    tau_s : float
        The Q-filter's time constant tau, s.

    Returns
    -------
    RobustVerdict
        ``ok`` (also its truth value), the edges tested and, if refuted, a plant of the box
        and its delta polynomial.
    """
    Nn, Dn = tf_polys(Pn)
    NC, DC = tf_polys(C)
    NQ, DQ = Q.polynomials(tau_s)
    X, Y = delta_parts(Nn, Dn, NC, DC, NQ, DQ)
    dirs = []
    kn, kd = len(unc.num_lower), len(unc.den_lower)
    for j in range(kn):  # coefficient of s^(kn-1-j) in N
        dirs.append(np.polymul(X, np.eye(kn)[j]))
    for j in range(kd):
        dirs.append(np.polymul(Y, np.eye(kd)[j]))
    n = max(len(d) for d in dirs)
    dirs = [np.concatenate([np.zeros(n - len(d)), d]) for d in dirs]
    lo, hi = unc.box()
    v = polytope_is_hurwitz(np.zeros(n), dirs, lo, hi)
    if v.ok:
        return RobustVerdict(True, tau_s, v.edges_tested)
    return RobustVerdict(False, tau_s, v.edges_tested, unc.plant(v.counterexample_q), v.counterexample)


@dataclass(frozen=True)
class TauStar:
    """tau* with its bracket: robustly stable at ``lower`` (and at every grid point below),
    not at ``upper``; ``bounded`` is False when no failure was found up to the search limit."""

    tau_star_s: float
    lower_s: float
    upper_s: float
    rtol: float
    bounded: bool
    counterexample: RobustVerdict | None = None


def tau_star(unc, Pn, C, Q: QFilter, *, tau_min: float = 1e-7, tau_max: float = 1.0,
             grid: int = 57, rtol: float = 1e-3) -> TauStar:
    """tau*, the largest tau up to which the loop is robustly stable (Theorem 1).

    A log-spaced scan from ``tau_min`` finds the first failure of :func:`robustly_stable`;
    bisection on the exact test then narrows the bracket to ``rtol``.

    Parameters
    ----------
    unc : CoefficientUncertainty
        The box of plants of Assumption 1, eq. (10).
    Pn : control.TransferFunction
        The nominal model P_n(s), eq. (9).
    C : control.TransferFunction
        The outer controller C(s).
    Q : QFilter
        The Q-filter of (13); its own tau is not used.
    tau_min : float, default 1e-7
        Smallest tau of the scan, s.
    tau_max : float, default 1.0
        Largest tau of the scan, s.
    grid : int, default 57
        Points of the log-spaced scan.
    rtol : float, default 1e-3
        Relative width of the final bracket.

    Returns
    -------
    TauStar
        ``tau_star_s`` (s) with its bracket; ``bounded`` is False (and ``tau_star_s`` is
        ``tau_max``) when no failure was found up to ``tau_max``, and ``tau_star_s`` is 0 when
        the loop fails already at ``tau_min``.
    """
    taus = np.geomspace(tau_min, tau_max, grid)
    last_ok = None
    first_bad = None
    for t in taus:
        verdict = robustly_stable(unc, Pn, C, Q, float(t))
        if verdict.ok:
            last_ok = float(t)
        else:
            first_bad = (float(t), verdict)
            break
    if first_bad is None:
        return TauStar(tau_max, tau_max, math.inf, rtol, False)
    if last_ok is None:
        return TauStar(0.0, 0.0, first_bad[0], rtol, True, first_bad[1])
    lo, (hi, bad) = last_ok, first_bad
    # geometric halving of log(hi / lo): 64 halvings reach float resolution from any bracket,
    # so the cap never binds; it keeps a wrong rtol or bracket from looping for ever
    for _ in range(128):
        if hi / lo <= 1.0 + rtol:
            break
        mid = math.sqrt(lo * hi)
        verdict = robustly_stable(unc, Pn, C, Q, mid)
        if verdict.ok:
            lo = mid
        else:
            hi, bad = mid, verdict
    return TauStar(lo, lo, hi, rtol, True, bad)


def design_q_filter(relative_degree: int, gain_ratio_range: tuple[float, float], *,
                    tau_s: float = 1.0, margin: float = 2.0) -> QFilter:
    """A Q-filter (13) of order = relative degree nu_q, N_Q = a_0, that makes p_f of (16b) Hurwitz.

    p_f(s) = D_Q(s) + (g - 1) a_0 = s^n + a_{n-1} s^{n-1} + ... + a_1 s + g a_0 must be
    Hurwitz for every gain ratio g = lim P/P_n in the given range (the root-locus rule of
    Shim and Jo). D_Q starts from the binomial (s + 1)^n; the locus of
    s (s^{n-1} + ... + a_1) + K stays stable for 0 < K < K_max, and a_0 is set to
    K_max / (margin g_max) (a_0 = 1 for n <= 2, where any K > 0 is stable).

    Parameters
    ----------
    relative_degree : int
        nu_q >= 1, at least the plant's relative degree nu.
    gain_ratio_range : tuple of float
        (lower, upper) of the high-frequency gain ratio, 0 < lower <= upper
        (e.g. from :meth:`CoefficientUncertainty.gain_ratio_bounds`).
    tau_s : float, default 1.0
        The filter's time constant tau, s.
    margin : float, default 2.0
        Factor by which a_0 g_max stays below K_max.

    Returns
    -------
    QFilter
        The filter, numerator (a_0,).

    Raises
    ------
    ValueError
        If the gain-ratio range is not positive (a sign change of the high-frequency gain
        cannot be handled by any Q) or ``relative_degree`` < 1.

    Examples
    --------
    >>> design_q_filter(1, (0.5, 2.0), tau_s=1e-3).denominator
    (1.0, 1.0)
    """
    from .polynomials import stability_interval

    g_lo, g_hi = (float(x) for x in gain_ratio_range)
    if not 0.0 < g_lo <= g_hi:
        raise ValueError(f"gain_ratio_range must be 0 < lower <= upper, got {gain_ratio_range!r}"
                         " (a sign change of the high-frequency gain cannot be handled by any Q)")
    n = int(relative_degree)
    if n < 1:
        raise ValueError(f"relative_degree must be >= 1, got {relative_degree!r}")
    den = np.array([float(math.comb(n, j)) for j in range(n + 1)])
    if n <= 2:
        a0 = 1.0
    else:
        base = den.copy()
        base[-1] = 0.0
        probe = base.copy()
        probe[-1] = 1e-9  # just inside the locus
        _, k_max = stability_interval(probe, np.eye(n + 1)[-1])
        a0 = (k_max + 1e-9) / (margin * g_hi)
    den[-1] = a0
    return QFilter((a0,), tuple(den), tau_s)
