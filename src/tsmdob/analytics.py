"""The closed-form quantities of a parameter set, as ``tsmdob model`` prints them."""

from __future__ import annotations

from .capstan import backlash_threshold, effective_stiffness
from .params.groups import TSMParams

#: JSON keys of ``tsmdob model --json``, with a label and a unit for the table.
MODEL_KEYS = {
    "lambda": ("lambda = mu_c * wrap (A13)", "-"),
    "segment_stiffness_N_per_m": ("k = E A f / l", "N/m"),
    "effective_stiffness_N_per_m": ("k_e (A20)", "N/m"),
    "backlash_m": ("xi_B at T_0 (A15)", "m"),
    "beta0": ("beta_0 (17)", "N/A"),
    "alpha1": ("alpha_1 = L_a (17)", "H"),
    "alpha0": ("alpha_0 = R_a (17)", "ohm"),
    "dc_gain_N_per_V": ("P(0) = beta_0 / alpha_0", "N/V"),
}


def model_summary(params: TSMParams) -> dict[str, float]:
    """lambda, k, k_e, xi_B, beta_0, alpha_1, alpha_0 and the DC gain of P(s)."""
    t = params.tendon
    lam = params.friction_exponent
    return {
        "lambda": lam,
        "segment_stiffness_N_per_m": t.segment_stiffness_N_per_m,
        "effective_stiffness_N_per_m": float(effective_stiffness(
            t.length_m, t.youngs_modulus_Pa, t.area_m2, lam)),
        "backlash_m": float(backlash_threshold(t.pretension_N, t.length_m, t.youngs_modulus_Pa,
                                               t.area_m2, lam)),
        "beta0": params.beta0,
        "alpha1": params.alpha1,
        "alpha0": params.alpha0,
        "dc_gain_N_per_V": params.dc_gain_N_per_V,
    }


def format_summary(params: TSMParams, summary: dict[str, float]) -> str:
    """The summary of :func:`model_summary` as text, one labelled line per quantity with its unit."""
    lines = [f"{params.name}:"]
    for key, val in summary.items():
        label, unit = MODEL_KEYS[key]
        lines.append(f"  {label:<28s} {val:>14.6g} {unit}")
    return "\n".join(lines)
