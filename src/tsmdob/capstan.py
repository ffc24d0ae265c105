"""Static tendon-sheath analytics, Appendix A of Lee (2025) (the capstan or
Euler-Eytelwein relations).

All functions are numpy-vectorised over their numeric arguments. ``direction`` is
sgn(xi_dot): +1 while pulling (the tendon slides toward the motor), -1 while
loosening. ``x`` is the arc length from the proximal (motor) end, m.

A route of several constant-curvature arcs, (A7)-(A8), is given by passing a
:class:`~tsmdob.params.SheathRoute` (or a sequence of ``(length_m, radius_m)``
pairs) as ``radius``; ``direction`` may then be one sign per arc.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params.groups import Arc, SheathRoute, TSMParams

__all__ = [
    "friction_exponent", "output_tension", "tension_profile", "elongation",
    "backlash_threshold", "effective_stiffness", "hysteresis_loop",
    "required_motor_torque", "StallCheck", "stall_check",
]


def friction_exponent(mu, length, radius, direction=1):
    """lambda = mu sgn(xi_dot) l / r, eq. (A13).

    Parameters
    ----------
    mu : float or array_like
        Coulomb friction coefficient mu between tendon and sheath (Table 2: 0.15).
    length : float or array_like
        Wrapped length l, m.
    radius : float or array_like
        Radius of curvature r, m.
    direction : float or array_like, default 1
        sgn(xi_dot): +1 pulling, -1 loosening.

    Returns
    -------
    numpy.ndarray
        lambda, dimensionless (a 0-d array for scalar inputs).

    Examples
    --------
    >>> import math
    >>> round(float(friction_exponent(0.15, 0.2, 0.4 / math.pi)), 4)  # Table 2, real plant
    0.2356
    """
    return np.asarray(mu, float) * np.sign(direction) * np.asarray(length, float) / np.asarray(
        radius, float)


def output_tension(T_in, lam):
    """T_out = T_in exp(-lambda), eq. (A16) (above the backlash).

    Parameters
    ----------
    T_in : float or array_like
        Proximal tension T_in, N.
    lam : float or array_like
        Friction exponent lambda of (A13); negative while loosening.

    Returns
    -------
    numpy.ndarray
        T_out, N.

    Examples
    --------
    >>> round(float(output_tension(10.0, 0.36)), 3)
    6.977
    """
    return np.asarray(T_in, float) * np.exp(-np.asarray(lam, float))


def _as_route(radius, direction):
    """(arc lengths, signed curvatures sgn/r per arc) for a route, or None for a scalar radius."""
    if isinstance(radius, SheathRoute):
        arcs = radius.arcs
    elif isinstance(radius, list | tuple) and radius and not np.isscalar(radius[0]):
        arcs = tuple(a if isinstance(a, Arc) else Arc(*a) for a in radius)
    else:
        return None
    lengths = np.array([a.length_m for a in arcs])
    dirs = np.sign(np.asarray(direction, float))
    if dirs.ndim > 1 or (dirs.ndim == 1 and dirs.shape != lengths.shape):
        raise ValueError(f"direction must be one sign or one sign per arc ({len(arcs)}), "
                         f"got {direction!r}")
    return lengths, np.broadcast_to(dirs, lengths.shape) / np.array([a.radius_m for a in arcs])


def _int_exp(c, x):
    """integral_0^x exp(-c s) ds = -expm1(-c x)/c, equal to x at c = 0."""
    c = np.asarray(c, float)
    x = np.asarray(x, float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        val = -np.expm1(-c * x) / c
    return np.where(c == 0.0, x, val)


def _single_arc(x, T_in, mu, radius, T0, direction):
    """T(x) and integral_0^x (T - T0) ds for one arc, closed forms (A6), (A9), (A11)-(A12)."""
    c = mu * np.sign(direction) / np.asarray(radius, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        l1 = np.log(T_in / T0) / c  # where T_in exp(-c l1) = T0
    l1 = np.where(np.isfinite(l1) & (l1 >= 0.0), l1, np.inf)
    l1 = np.where(T_in == T0, 0.0, l1)
    xe = np.minimum(x, l1)
    T = np.where(x >= l1, T0, T_in * np.exp(-c * x))
    return T, T_in * _int_exp(c, xe) - T0 * xe


def _route_point(x, T_in, mu, T0, lengths, kappas):
    """The same for a route of arcs, one point: walk the arcs up to x (A7)-(A9)."""
    start, Ta, integral = 0.0, T_in, 0.0
    last = len(lengths) - 1
    for j, (L, kap) in enumerate(zip(lengths, kappas, strict=True)):
        end = math.inf if j == last else start + L  # beyond the route: extend the last arc
        if x < start:
            break
        if Ta == T0:
            return T0, integral
        c = mu * kap
        seg = min(end, x) - start
        T_end = Ta * math.exp(-c * seg)
        if T0 > 0.0 and c != 0.0 and (Ta - T0) * (T_end - T0) <= 0.0:
            s1 = math.log(Ta / T0) / c  # l_1 lies in this arc
            return T0, integral + Ta * float(_int_exp(c, s1)) - T0 * s1
        integral += Ta * float(_int_exp(c, seg)) - T0 * seg
        if x <= end:
            return T_end, integral
        Ta, start = Ta * math.exp(-c * L), end
    return Ta, integral


def _profile(x, T_in, mu, radius, T0, direction):
    x, T_in, mu, T0 = (np.asarray(a, float) for a in (x, T_in, mu, T0))
    route = _as_route(radius, direction)
    if route is None:
        return _single_arc(x, T_in, mu, radius, T0, direction)
    lengths, kappas = route
    point = np.vectorize(lambda *a: _route_point(*a, lengths, kappas), otypes=[float, float])
    return point(x, T_in, mu, T0)


def tension_profile(x, T_in, mu, radius, T0=0.0, direction=1):
    """Tension T(x) along the tendon, eqs. (A6), (A8), (A9).

    T(x) = T_in exp(-mu phi(x)), phi(x) = integral_0^x sgn(xi_dot)/r ds (A7), for x < l_1,
    and T0 for x >= l_1, where l_1 = min{x >= 0 : T(x) = T0} (infinity if there is none),
    as (A9) defines it.

    Parameters
    ----------
    x : float or array_like
        Arc length from the motor end, m.
    T_in : float or array_like
        Proximal tension T_in, N.
    mu : float or array_like
        Coulomb friction coefficient mu.
    radius : float or SheathRoute or sequence of (length_m, radius_m)
        The sheath's radius of curvature r, m (``inf``: straight), or a route of arcs from the
        motor end, (A7)-(A8).
    T0 : float or array_like, default 0.0
        Pretension T_0, N.
    direction : float or array_like, default 1
        sgn(xi_dot): +1 pulling (the tendon slides toward the motor), -1 loosening; one sign
        or, for a route, one per arc.

    Returns
    -------
    numpy.ndarray
        T(x), N.
    """
    return _profile(x, T_in, mu, radius, T0, direction)[0]


def elongation(x, T_in, mu, radius, E, A, T0=0.0, direction=1):
    """Tendon elongation delta(x), eqs. (A10)-(A12).

    delta(x) = (1/(E A)) integral_0^min(x, l_1) (T(s) - T0) ds; for a single arc, with
    c = mu sgn(xi_dot)/r, delta(x) = [(T_in/c)(1 - exp(-c x)) - T0 x]/(E A) for x < l_1 and
    delta(l_1) beyond.

    Parameters
    ----------
    x : float or array_like
        Arc length from the motor end, m.
    T_in : float or array_like
        Proximal tension T_in, N.
    mu : float or array_like
        Coulomb friction coefficient mu.
    radius : float or SheathRoute or sequence of (length_m, radius_m)
        The sheath's radius of curvature r, m (``inf``: straight), or a route of arcs from the
        motor end, (A7)-(A8).
    E : float
        Young's modulus E, Pa (Table 2: 200e9).
    A : float
        Cross-section area A, m^2 (Table 2: 1e-6).
    T0 : float or array_like, default 0.0
        Pretension T_0, N.
    direction : float or array_like, default 1
        sgn(xi_dot): +1 pulling (the tendon slides toward the motor), -1 loosening; one sign
        or, for a route, one per arc.

    Returns
    -------
    numpy.ndarray
        delta(x), m.
    """
    EA = np.asarray(E, float) * np.asarray(A, float)
    return _profile(x, T_in, mu, radius, T0, direction)[1] / EA


def backlash_threshold(T0, length, E, A, lam):
    """xi_B = (T0 l/(E A)) (exp(lambda) - lambda - 1)/lambda, eq. (A15); 0 at lambda = 0.

    Parameters
    ----------
    T0 : float or array_like
        Pretension T_0, N.
    length : float or array_like
        Tendon length l, m.
    E : float or array_like
        Young's modulus E, Pa.
    A : float or array_like
        Cross-section area A, m^2.
    lam : float or array_like
        Friction exponent lambda of (A13).

    Returns
    -------
    numpy.ndarray
        The backlash xi_B, m: the proximal displacement before the distal end moves (A14).
    """
    lam = np.asarray(lam, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = (np.expm1(lam) - lam) / lam
    # expm1(lam) - lam cancels for small lam: use its series there (error < lam^5/720)
    series = lam * (1 / 2 + lam * (1 / 6 + lam * (1 / 24 + lam / 120)))
    ratio = np.where(np.abs(lam) < 1e-3, series, ratio)
    return np.asarray(T0, float) * np.asarray(length, float) / (
        np.asarray(E, float) * np.asarray(A, float)) * ratio


def effective_stiffness(length, E, A, lam):
    """k_e = (E A / l) lambda / (exp(lambda) - 1), eq. (A20); E A / l at lambda = 0.

    Parameters
    ----------
    length : float or array_like
        Tendon length l, m.
    E : float or array_like
        Young's modulus E, Pa.
    A : float or array_like
        Cross-section area A, m^2.
    lam : float or array_like
        Friction exponent lambda of (A13).

    Returns
    -------
    numpy.ndarray
        k_e, N/m, in T_out - T_0 = k_e (delta(l) - xi_B) of (A19).

    Examples
    --------
    >>> float(effective_stiffness(0.2, 200e9, 1e-6, 0.0))
    1000000.0
    """
    lam = np.asarray(lam, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = lam / np.expm1(lam)
    ratio = np.where(lam == 0.0, 1.0, ratio)
    return np.asarray(E, float) * np.asarray(A, float) / np.asarray(length, float) * ratio


def hysteresis_loop(T_in_path, lam, T_out0=None):
    """Quasi-static T_out along a load-unload path of T_in, eq. (A16) both ways.

    While pulling T_out = T_in exp(-lambda); while loosening T_out = T_in exp(+lambda);
    after each reversal T_out stays flat until T_in reaches the other branch. This is
    T_out[k] = clip(T_out[k-1], T_in[k] e^-lambda, T_in[k] e^+lambda), with lambda >= 0.

    For a cycle 0 -> T -> 0 of the input the loop area is T^2 e^(-2 lambda) sinh(lambda):
    it grows with lambda at a fixed *output* peak, but at a fixed *input* amplitude it is
    largest at tanh(lambda) = 1/2 (lambda = 0.549) and shrinks beyond.

    Parameters
    ----------
    T_in_path : array_like
        The proximal tension T_in at successive points of the path, N (1-D, non-empty).
    lam : float
        Friction exponent lambda >= 0, the branches' half-width.
    T_out0 : float, optional
        T_out at the first point, N. Default: the pulling branch, T_in[0] exp(-lambda).

    Returns
    -------
    numpy.ndarray
        T_out along the path, N.

    Raises
    ------
    ValueError
        If ``T_in_path`` is not a non-empty 1-D sequence, or ``lam`` < 0.

    Examples
    --------
    >>> hysteresis_loop([0.0, 10.0, 5.0], 0.0).tolist()
    [0.0, 10.0, 5.0]
    """
    path = np.asarray(T_in_path, float)
    if path.ndim != 1 or path.size == 0:
        raise ValueError(f"T_in_path must be a non-empty 1-D sequence, got shape {path.shape}")
    lam = float(lam)
    if not lam >= 0.0:
        raise ValueError(f"lam must be >= 0 (the branch half-width), got {lam!r}")
    lo, hi = path * math.exp(-lam), path * math.exp(lam)
    out = np.empty_like(path)
    prev = lo[0] if T_out0 is None else float(T_out0)
    for k in range(path.size):
        prev = min(max(prev, lo[k]), hi[k])
        out[k] = prev
    return out


def required_motor_torque(T_out, lam, rho_l, eta, n_g):
    """Rotor torque tau_m = rho_l exp(lambda) T_out / (eta n_g) that holds T_out at stall (Section 2.1).

    Parameters
    ----------
    T_out : float or array_like
        Distal tension T_out, N.
    lam : float or array_like
        Friction exponent lambda of (A13).
    rho_l : float or array_like
        Motor pulley radius rho_l, m.
    eta : float or array_like
        Gear efficiency eta.
    n_g : float or array_like
        Gear ratio n_g.

    Returns
    -------
    numpy.ndarray
        tau_m, N m (at the rotor).
    """
    return np.asarray(rho_l) * np.exp(np.asarray(lam)) * np.asarray(T_out) / (
        np.asarray(eta) * np.asarray(n_g))


@dataclass(frozen=True)
class StallCheck:
    """Result of :func:`stall_check`: does the motor's continuous torque cover T_out?"""

    T_out_N: float
    force_N: float
    required_torque_Nm: float
    required_current_A: float
    continuous_torque_Nm: float
    ok: bool


def stall_check(params: TSMParams, *, T_out_N: float | None = None,
                force_N: float | None = None) -> StallCheck:
    """Stall condition of Section 2.1: tau_cont >= K_t i_a = rho_l e^lambda T_out/(eta n_g).

    Give exactly one of the distal tension ``T_out_N`` or the contact force ``force_N``
    (F_ext = rho_r T_out / h).

    Parameters
    ----------
    params : TSMParams
        The plant (motor, link and friction).
    T_out_N : float, optional
        Distal tension T_out, N.
    force_N : float, optional
        Contact force F_ext, N.

    Returns
    -------
    StallCheck
        T_out (N), F_ext (N), the required torque (N m) and current (A), the motor's
        continuous torque (N m) and ``ok``.

    Raises
    ------
    ValueError
        If neither or both of ``T_out_N`` and ``force_N`` are given.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> chk = stall_check(load_preset("lee2025-real"), force_N=5.0)
    >>> round(chk.T_out_N, 6)
    25.0
    """
    if (T_out_N is None) == (force_N is None):
        raise ValueError("stall_check needs exactly one of T_out_N and force_N")
    if T_out_N is None:
        T_out_N = float(force_N) / params.link.force_per_tension
    m = params.motor
    tau = float(required_motor_torque(T_out_N, params.friction_exponent,
                                      params.link.motor_pulley_radius_m, m.efficiency,
                                      m.gear_ratio))
    return StallCheck(T_out_N=float(T_out_N), force_N=float(T_out_N) * params.link.force_per_tension,
                      required_torque_Nm=tau, required_current_A=tau / m.torque_constant_Nm_per_A,
                      continuous_torque_Nm=m.continuous_torque_Nm,
                      ok=bool(tau <= m.continuous_torque_Nm))
