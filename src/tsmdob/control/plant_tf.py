"""The first-order motor-driven TSM model, eqs. (7)-(9) and (17)."""

from __future__ import annotations

from typing import NamedTuple

from ..params.groups import TSMParams


class FirstOrderCoefficients(NamedTuple):
    """P(s) = beta0 / (alpha1 s + alpha0), eq. (17)."""

    beta0: float  # eta n_g rho_r K_t exp(-lambda) / (rho_l h), N/A
    alpha1: float  # L_a, H
    alpha0: float  # R_a, ohm


def first_order_coefficients(params: TSMParams) -> FirstOrderCoefficients:
    return FirstOrderCoefficients(params.beta0, params.alpha1, params.alpha0)


def first_order_plant(params: TSMParams):
    """P(s) = beta_0/(alpha_1 s + alpha_0) from voltage v_m (V) to F_ext (N), eq. (8)/(17).

    With the nominal preset this is P_n(s) of eq. (9). The coefficients are
    available by name from :func:`first_order_coefficients` (and as
    ``params.beta0``, ``params.alpha1``, ``params.alpha0``).
    """
    import control

    c = first_order_coefficients(params)
    return control.tf([c.beta0], [c.alpha1, c.alpha0], inputs="v_m", outputs="F_ext",
                      name=f"P[{params.name}]")
