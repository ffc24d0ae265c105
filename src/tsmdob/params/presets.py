"""The paper's parameter sets, Tables 2-4 of Lee (2025).

Values the paper does not give are tsmdob's assumptions, marked as such:

* ``tendon.pretension_N = 0``: the segment model (22) has zero tension at rest
  (x_i = (i-1) l/f), so the T_0 of (A9) is 0 for the simulated plant.
* ``link.joint_inertia_kg_m2 = link.joint_damping_Nms_per_rad = 0``: the robot
  is static in the simulation (F_ext = rho_r T_out / h).
* ``motor.continuous_torque_Nm = 0.012``: the paper names the stall condition of
  Section 2.1 but gives no rating. 12 mN m is an assumed rating typical of a
  small DC motor with K_t = 7.68 mN m/A (about 1.6 A continuous); change it for
  your motor.
"""

from __future__ import annotations

import math

from .groups import Controller, Friction, Link, Motor, SheathRoute, Tendon, TSMParams

__all__ = ["PRESETS", "load_preset", "preset_names"]

_TABLE4 = Controller(proportional_gain_V_per_N=0.1, integral_gain_V_per_Ns=1000.0,
                     q_time_constant_s=0.001)


def _tendon() -> Tendon:
    return Tendon(youngs_modulus_Pa=200e9, area_m2=1e-6, length_m=0.2, segments=20,
                  # Table 2 gives one segment of the f = 20 chain: m = 8e-5 kg, b = 8e-4 N s/m
                  mass_kg=8e-5 * 20, damping_Ns=8e-4 * 0.2 / 20, pretension_N=0.0)


def _real() -> TSMParams:
    return TSMParams(
        name="lee2025-real",
        motor=Motor(torque_constant_Nm_per_A=7.68e-3, back_emf_constant_Vs_per_rad=7.68e-3,
                    resistance_ohm=2.6, inductance_H=0.18e-3, gear_ratio=70.0, efficiency=0.621,
                    inertia_kg_m2=2.18e-3, damping_Nms_per_rad=1.5e-3, continuous_torque_Nm=0.012),
        tendon=_tendon(),
        route=SheathRoute.single_arc(0.2, 0.4 / math.pi),
        friction=Friction(coulomb_coefficient=0.15, dahl_stiffness_per_m=2e7),
        link=Link(motor_pulley_radius_m=0.01, joint_pulley_radius_m=0.01, contact_length_m=0.05),
        controller=_TABLE4,
    )


def _nominal() -> TSMParams:
    return TSMParams(
        name="lee2025-nominal",
        motor=Motor(torque_constant_Nm_per_A=7e-3, back_emf_constant_Vs_per_rad=7e-3,
                    resistance_ohm=3.0, inductance_H=0.2e-3, gear_ratio=70.0, efficiency=0.5,
                    inertia_kg_m2=2e-3, damping_Nms_per_rad=1e-3, continuous_torque_Nm=0.012),
        tendon=_tendon(),
        route=SheathRoute.single_arc(0.2, 0.1),
        friction=Friction(coulomb_coefficient=0.18, dahl_stiffness_per_m=2e7),
        link=Link(motor_pulley_radius_m=0.01, joint_pulley_radius_m=0.01, contact_length_m=0.045),
        controller=_TABLE4,
    )


PRESETS = {
    "lee2025-real": ("Lee (2025) real plant, Tables 2-4 'Real Value' column", _real),
    "lee2025-nominal": ("Lee (2025) nominal model, Tables 2-4 'Nominal Value' column", _nominal),
}


def preset_names() -> list[str]:
    """The names of the presets accepted by :func:`load_preset`."""
    return list(PRESETS)


def load_preset(name: str) -> TSMParams:
    """The named parameter preset.

    Parameters
    ----------
    name : str
        One of :func:`preset_names` (see ``tsmdob presets``): ``"lee2025-real"`` (Tables 2-4,
        'Real Value' column) or ``"lee2025-nominal"`` (the 'Nominal Value' column).

    Returns
    -------
    TSMParams
        A new parameter set, SI units throughout.

    Raises
    ------
    ValueError
        If ``name`` is not a preset's name.

    Examples
    --------
    >>> p = load_preset("lee2025-real")
    >>> p.tendon.segments
    20
    """
    if not isinstance(name, str):
        raise ValueError(f"preset must be one of {', '.join(PRESETS)}, got {name!r}")
    try:
        return PRESETS[name][1]()
    except KeyError:
        raise ValueError(
            f"preset must be one of {', '.join(PRESETS)}, got {name!r}") from None
