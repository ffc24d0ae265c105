"""The first-order motor-driven TSM model, eqs. (7)-(9) and (17)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..params.groups import TSMParams


class FirstOrderCoefficients(NamedTuple):
    """P(s) = beta0 / (alpha1 s + alpha0), eq. (17)."""

    beta0: float  # eta n_g rho_r K_t exp(-lambda) / (rho_l h), N/A
    alpha1: float  # L_a, H
    alpha0: float  # R_a, ohm


def first_order_coefficients(params: TSMParams) -> FirstOrderCoefficients:
    """The coefficients of P(s) = beta_0/(alpha_1 s + alpha_0), eq. (8)/(17), by name.

    Parameters
    ----------
    params : TSMParams
        The plant (or the nominal preset, for P_n of eq. (9)).

    Returns
    -------
    FirstOrderCoefficients
        ``beta0`` (N/A), ``alpha1`` = L_a (H), ``alpha0`` = R_a (ohm).

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> c = first_order_coefficients(load_preset("lee2025-nominal"))
    >>> round(c.alpha0, 6)
    3.0
    """
    return FirstOrderCoefficients(params.beta0, params.alpha1, params.alpha0)


def first_order_plant(params: TSMParams):
    """P(s) = beta_0/(alpha_1 s + alpha_0) from voltage v_m (V) to F_ext (N), eq. (8)/(17).

    With the nominal preset this is P_n(s) of eq. (9).

    Parameters
    ----------
    params : TSMParams
        The plant: beta_0 = eta n_g rho_r K_t exp(-lambda)/(rho_l h) (N/A), alpha_1 = L_a (H),
        alpha_0 = R_a (ohm). The coefficients are available by name from
        :func:`first_order_coefficients` (and as ``params.beta0``, ``params.alpha1``,
        ``params.alpha0``).

    Returns
    -------
    control.TransferFunction
        P(s) in N/V, input ``v_m``, output ``F_ext``.

    Examples
    --------
    >>> from tsmdob.params import load_preset
    >>> Pn = first_order_plant(load_preset("lee2025-nominal"))
    >>> Pn.poles().real.round(1)
    array([-15000.])
    """
    import control

    c = first_order_coefficients(params)
    return control.tf([c.beta0], [c.alpha1, c.alpha0], inputs="v_m", outputs="F_ext",
                      name=f"P[{params.name}]")


def stretch_inductance_H(params: TSMParams) -> float:
    """L_s [H], the inductance the tendon's stretch adds to the motor under the stall
    reading: the stretch turns the motor pulley (theta_l' = -v_1/rho_l), whose back-EMF
    K_e n_g theta_l' then acts like L_s di/dt. With T_in = k_T i (k_T = eta n_g K_t/rho_l)
    and, while the tendon slides in the pulling direction, d delta(l)/d T_in =
    l (1 - exp(-lambda)) / (lambda E A) from (A12) (= exp(-lambda)/k_e of (A20)),

        L_s = (K_e n_g / rho_l) k_T d delta(l)/d T_in.
    """
    m, t = params.motor, params.tendon
    lam = params.friction_exponent
    compliance = t.length_m / t.axial_stiffness_N * (-math.expm1(-lam) / lam if lam > 0 else 1.0)
    k_emf = m.back_emf_constant_Vs_per_rad * m.gear_ratio / params.link.motor_pulley_radius_m
    return k_emf * params.torque_to_tension_N_per_A * compliance


def compliance_aware_coefficients(params: TSMParams) -> FirstOrderCoefficients:
    """(beta_0, alpha_1 + L_s, alpha_0): the first-order model (8) with the stretch's
    back-EMF (:func:`stretch_inductance_H`) in its time constant."""
    return FirstOrderCoefficients(params.beta0, params.alpha1 + stretch_inductance_H(params), params.alpha0)


def compliance_aware_plant(params: TSMParams):
    """P(s) = beta_0 / ((alpha_1 + L_s) s + alpha_0): the stall plant's real first-order
    behaviour from voltage to F_ext while the tendon slides (python-control)."""
    import control

    c = compliance_aware_coefficients(params)
    return control.tf([c.beta0], [c.alpha1, c.alpha0], inputs="v_m", outputs="F_ext",
                      name=f"P_compliant[{params.name}]")


def dynamic_model_polys(p: TSMParams) -> tuple[np.ndarray, np.ndarray]:
    """(N, D) of the dynamic-coupling model, relative degree 3: the motor shaft (2)
    drives the tendon as one spring of stiffness K = k/(f + 1) (the f + 1 springs of
    the chain in series, friction ignored), T_out = e^-lambda T_in, F = (rho_r/h) T_out:

        F/v = e^-lambda (rho_r/h) K rho_l eta n_g K_t /
              [(L s + R)(J s^2 + B s + rho_l^2 K) + eta n_g^2 K_t K_e s]
    """
    m, t, ln = p.motor, p.tendon, p.link
    K = t.segment_stiffness_N_per_m / (t.segments + 1)
    kt = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    num = np.array([math.exp(-p.friction_exponent) * ln.force_per_tension * K * ln.motor_pulley_radius_m * kt])
    mech = np.array([m.inertia_kg_m2, m.damping_Nms_per_rad, ln.motor_pulley_radius_m**2 * K])
    den = np.polymul([m.inductance_H, m.resistance_ohm], mech)
    den = den + np.array([0.0, 0.0, kt * m.gear_ratio * m.back_emf_constant_Vs_per_rad, 0.0])
    return num, den


#: the outputs of :func:`dynamic_model_outputs`, names of :data:`tsmdob.control.contract.MEASUREMENTS`
DYNAMIC_MODEL_OUTPUTS = ("force_N", "motor_angle_rad", "current_A")


def dynamic_model_outputs(p: TSMParams) -> tuple[np.ndarray, dict]:
    """(D, {output: N_output}) of the dynamic-coupling model of :func:`dynamic_model_polys`
    with every output it has over the one denominator (highest power first), input v_m [V]:

    * ``force_N``: N_F = e^-lambda (rho_r/h) K rho_l eta n_g K_t (:func:`dynamic_model_polys`'s N);
    * ``motor_angle_rad``: theta_l, the motor pulley's angle, N_theta = eta n_g K_t
      (from (2) with T_in = rho_l K theta_l: theta_l (J s^2 + B s + rho_l^2 K) = eta n_g K_t i_a);
    * ``current_A``: i_a, N_i = J s^2 + B s + rho_l^2 K (from (1) with the back-EMF K_e n_g s theta_l),

    with D = (L s + R)(J s^2 + B s + rho_l^2 K) + eta n_g^2 K_t K_e s. The states behind
    it are (i_a, theta_l, theta_l'), so D is that realisation's characteristic polynomial.
    Every coefficient of D and of each N is a sum of products of positive parameters
    (and e^-lambda, monotone in mu_c and r), so each is monotone in each parameter.
    """
    m, t, ln = p.motor, p.tendon, p.link
    K = t.segment_stiffness_N_per_m / (t.segments + 1)
    kt = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
    N_F, D = dynamic_model_polys(p)
    mech = np.array([m.inertia_kg_m2, m.damping_Nms_per_rad, ln.motor_pulley_radius_m**2 * K])
    return D, {"force_N": N_F, "motor_angle_rad": np.array([kt]), "current_A": mech}
