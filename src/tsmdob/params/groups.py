"""Frozen, validated parameter groups, grouped as the paper groups them.

SI units throughout; every field name carries its unit. Paper symbols are given
beside each field. Derived quantities (k, T_pre, lambda, beta_0, ...) are
properties, never stored, so they cannot disagree with the fields they come from.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields

import numpy as np

from . import validate as v
from .friction_laws import FRICTION_MODELS, friction_law

__all__ = ["Motor", "Tendon", "Arc", "SheathRoute", "Friction", "Link", "Environment", "Drive", "Controller",
           "TSMParams",
           "FRICTION_MODELS", "PRETENSION_HOLDS", "is_default"]


#: Physical parameters in SI units stay below this magnitude (beyond it the models'
#: matrices overflow or become singular long before the physics means anything).
MAX_MAGNITUDE = 1e30


#: what holds a pretensioned tendon at rest (``tendon.pretension_hold``)
PRETENSION_HOLDS = ("motor_bias", "controller")


def is_default(group, name: str) -> bool:
    """Whether an optional field (one with a default) of a parameter group holds its
    default value; such fields are left out of written TOML, so files of the paper's
    model stay as they were."""
    fld = next(f for f in fields(group) if f.name == name)
    return fld.default is not dataclasses.MISSING and getattr(group, name) == fld.default



def _coerce(obj, group: str, rules: dict):
    """Run each field through its rule and store the coerced value; finite floats must
    also stay below :data:`MAX_MAGNITUDE` (infinity only where the rule allows it)."""
    for f in fields(obj):
        rule = rules[f.name]
        value = rule(f"{group}.{f.name}", getattr(obj, f.name))
        if isinstance(value, float) and math.isfinite(value) and abs(value) > MAX_MAGNITUDE:
            raise ValueError(f"{group}.{f.name} must be at most {MAX_MAGNITUDE:g} in magnitude (SI units), "
                             f"got {value!r}")
        object.__setattr__(obj, f.name, value)


@dataclass(frozen=True)
class Motor:
    """DC motor and gearbox, Table 1 / Table 3, eqs. (1)-(2)."""

    torque_constant_Nm_per_A: float  # K_t
    back_emf_constant_Vs_per_rad: float  # K_e
    resistance_ohm: float  # R_a
    inductance_H: float  # L_a
    gear_ratio: float  # n_g
    efficiency: float  # eta, in (0, 1]
    inertia_kg_m2: float  # J_tot = J_m n_g^2 + J_l, referred to the load shaft
    damping_Nms_per_rad: float  # B_tot = B_m n_g^2 + B_l
    continuous_torque_Nm: float  # continuous (stall) torque rating of the rotor, Sec. 2.1

    def __post_init__(self):
        _coerce(self, "motor", {
            "torque_constant_Nm_per_A": v.positive,
            "back_emf_constant_Vs_per_rad": v.nonnegative,
            "resistance_ohm": v.positive,
            "inductance_H": v.positive,
            "gear_ratio": v.positive,
            "efficiency": lambda n, x: v.in_range(n, x, 0.0, 1.0),
            "inertia_kg_m2": v.positive,
            "damping_Nms_per_rad": v.nonnegative,
            "continuous_torque_Nm": v.positive,
        })


@dataclass(frozen=True)
class Tendon:
    """Tendon and its discrete-segment model, Table 2, eqs. (21)-(24), (A9)-(A10).

    The fields describe the tendon, not the mesh: changing ``segments`` describes the
    same tendon more finely. Each of the f segments has mass m = ``mass_kg`` / f, spring
    k = E A f / l and damper b = ``damping_Ns`` f / l (a Kelvin-Voigt rod: tension
    E A strain + ``damping_Ns`` strain rate), so the total mass, the end-to-end
    stiffness k/f and damping b/f, and the wrap stay fixed. Table 2's m = 8e-5 kg and
    b = 8e-4 N s/m at f = 20 are ``mass_kg`` = 1.6e-3 kg and ``damping_Ns`` = 8e-6 N s.
    """

    youngs_modulus_Pa: float  # E
    area_m2: float  # A
    length_m: float  # l, free length
    segments: int  # f, number of segments (>= 2 for the chain of (21)-(24))
    mass_kg: float  # the whole tendon's mass; one segment's is m = mass_kg / f
    damping_Ns: float  # strain damping of the tendon (eta A); a segment's damper is b = damping_Ns f / l
    #: T_0 of (A9): the tension along the whole tendon at rest, a real pre-stretch of the
    #: segment springs (0 in the paper's simulation)
    pretension_N: float = 0.0
    #: true: the springs carry tension only (zero force when compressed: the tendon goes
    #: slack), and so does the motor end; false: the paper's linear springs, which can push
    slack: bool = False
    #: what holds T_0 at rest: "motor_bias" (the drive adds the holding voltage
    #: R_a i_0, i_0 = rho_l T_0 / (eta n_g K_t), so rest is an equilibrium under any
    #: controller) or "controller" (the motor starts at i_0 but the controller must supply
    #: the voltage; without integral action the tendon relaxes)
    pretension_hold: str = "motor_bias"

    def __post_init__(self):
        _coerce(self, "tendon", {
            "youngs_modulus_Pa": v.positive,
            "area_m2": v.positive,
            "length_m": v.positive,
            "segments": lambda n, x: v.whole(n, x, 2),
            "mass_kg": v.positive,
            "damping_Ns": v.nonnegative,
            "pretension_N": v.nonnegative,
            "slack": v.flag,
            "pretension_hold": lambda n, x: v.choice(n, x, PRETENSION_HOLDS),
        })

    @property
    def axial_stiffness_N(self) -> float:
        """E A, N."""
        return self.youngs_modulus_Pa * self.area_m2

    @property
    def segment_stiffness_N_per_m(self) -> float:
        """k = E A f / l (Table 2)."""
        return self.axial_stiffness_N * self.segments / self.length_m

    @property
    def segment_mass_kg(self) -> float:
        """m = mass_kg / f, one segment's mass (Table 2: 8e-5 kg)."""
        return self.mass_kg / self.segments

    @property
    def segment_damping_Ns_per_m(self) -> float:
        """b = damping_Ns f / l, the damper between neighbouring segments (Table 2: 8e-4 N s/m)."""
        return self.damping_Ns * self.segments / self.length_m

    @property
    def segment_length_m(self) -> float:
        """l/f, one segment's rest length, m (Table 2: 0.01 m)."""
        return self.length_m / self.segments

    @property
    def segment_pretension_N(self) -> float:
        """T_pre = k l / f, the springs' rest-length term of (22) (Table 2: 2e5 N)."""
        return self.segment_stiffness_N_per_m * self.segment_length_m


@dataclass(frozen=True)
class Arc:
    """One constant-curvature piece of the sheath route. ``radius_m = inf`` is straight."""

    length_m: float
    radius_m: float

    def __post_init__(self):
        _coerce(self, "route.arcs[]", {
            "length_m": v.positive,
            "radius_m": lambda n, x: v.positive(n, x, allow_inf=True),
        })

    @property
    def wrap_rad(self) -> float:
        """The arc's wrap angle length_m/radius_m, rad (0 for a straight arc)."""
        return self.length_m / self.radius_m


@dataclass(frozen=True)
class SheathRoute:
    """The sheath's centre line as consecutive arcs from the motor end, (A7)-(A8).

    The route's total length must equal the tendon's free length (checked by
    :class:`TSMParams`, relative tolerance 1e-9): the tendon lies in the sheath
    along its whole length, as in the paper's Figure 1.
    """

    arcs: tuple[Arc, ...]

    def __post_init__(self):
        arcs = self.arcs
        if isinstance(arcs, Arc):
            arcs = (arcs,)
        try:
            arcs = tuple(arcs)
        except TypeError:
            raise ValueError(f"route.arcs must be a list of arcs, got {self.arcs!r}") from None
        if not arcs:
            raise ValueError("route.arcs must hold at least one arc, got []")
        checked = []
        for j, a in enumerate(arcs):
            if isinstance(a, dict):
                unknown = set(a) - {"length_m", "radius_m"}
                if unknown or len(a) != 2:
                    raise ValueError(
                        f"route.arcs[{j}] must have exactly the keys length_m and radius_m, "
                        f"got {sorted(a)}")
                a = Arc(**a)
            elif isinstance(a, tuple | list) and len(a) == 2:
                a = Arc(*a)
            if not isinstance(a, Arc):
                raise ValueError(f"route.arcs[{j}] must be an Arc, got {a!r}")
            checked.append(a)
        object.__setattr__(self, "arcs", tuple(checked))

    @classmethod
    def single_arc(cls, length_m: float, radius_m: float) -> SheathRoute:
        """A route of one arc of length ``length_m`` and radius ``radius_m``, both in m."""
        return cls((Arc(length_m, radius_m),))

    @property
    def length_m(self) -> float:
        """The route's total length, the sum of its arcs' lengths, m."""
        return math.fsum(a.length_m for a in self.arcs)

    @property
    def wrap_rad(self) -> float:
        """Total wrap angle, the integral of 1/r(x) over the route (A7)."""
        return math.fsum(a.wrap_rad for a in self.arcs)

    def wrap_between(self, x0: float, x1: float) -> float:
        """Wrap angle (rad) of the route between arc lengths x0 <= x1 (m)."""
        total, start = 0.0, 0.0
        for a in self.arcs:
            end = start + a.length_m
            lo, hi = max(x0, start), min(x1, end)
            if hi > lo:
                total += (hi - lo) / a.radius_m
            start = end
        return total


@dataclass(frozen=True)
class Friction:
    """Tendon-sheath friction, proportional to each segment's normal force (the capstan).

    ``model`` selects the law (equations in :mod:`tsmdob.kernels.friction`):

    * ``"dahl"`` (the paper's, eqs. (21), (A2)): ``coulomb_coefficient`` mu_c and
      ``dahl_stiffness_per_m`` sigma;
    * ``"lugre"`` with a Stribeck curve: mu_c, ``static_coefficient`` mu_s >= mu_c
      (default mu_c), ``stribeck_velocity_m_per_s`` v_s, sigma_0 =
      ``dahl_stiffness_per_m``, ``microdamping_s_per_m`` sigma_1 and
      ``viscous_coefficient_s_per_m`` sigma_2; steady sliding at v gives the coefficient
      mu_c + (mu_s - mu_c) exp(-(v/v_s)^2) + sigma_2 abs(v);
    * ``"coulomb"``, regularised: mu_c tanh(v / v_reg) + sigma_2 v with
      ``regularization_velocity_m_per_s`` v_reg (``dahl_stiffness_per_m`` unused);
    * any law added later (:data:`tsmdob.params.friction_laws.FRICTION_MODELS`, the one
      list of the laws, with the fields each one reads).

    A field the chosen law does not use must keep its default."""

    coulomb_coefficient: float  # mu_c
    dahl_stiffness_per_m: float  # sigma (sigma_0 of LuGre), slope of mu_d against displacement at mu_d = 0
    model: str = "dahl"
    static_coefficient: float | None = None  # mu_s; None: equal to mu_c (see :attr:`mu_s`)
    stribeck_velocity_m_per_s: float = 1e-3
    microdamping_s_per_m: float = 0.0
    viscous_coefficient_s_per_m: float = 0.0
    regularization_velocity_m_per_s: float = 1e-4

    def __post_init__(self):
        _coerce(self, "friction", {
            "coulomb_coefficient": v.nonnegative,
            "dahl_stiffness_per_m": v.positive,
            "model": lambda n, x: v.choice(n, x, tuple(FRICTION_MODELS)),
            "static_coefficient": lambda n, x: None if x is None else v.nonnegative(n, x),
            "stribeck_velocity_m_per_s": v.positive,
            "microdamping_s_per_m": v.nonnegative,
            "viscous_coefficient_s_per_m": v.nonnegative,
            "regularization_velocity_m_per_s": v.positive,
        })
        if self.mu_s < self.coulomb_coefficient:
            raise ValueError(f"friction.static_coefficient must be >= friction.coulomb_coefficient "
                             f"({self.coulomb_coefficient!r}), got {self.static_coefficient!r}")
        used = friction_law(self.model).fields
        for f in fields(self):
            if f.name not in used and f.name != "model" and f.default is not dataclasses.MISSING \
                    and not is_default(self, f.name):
                users = ", ".join(repr(m) for m, law in FRICTION_MODELS.items() if f.name in law.fields)
                raise ValueError(f"friction.{f.name} is not used by friction.model = {self.model!r} (it is used "
                                 f"by {users}); "
                                 f"got {getattr(self, f.name)!r}, leave it out or change the model")

    @property
    def mu_s(self) -> float:
        """The static coefficient in use: ``static_coefficient``, or mu_c if unset."""
        return self.coulomb_coefficient if self.static_coefficient is None else self.static_coefficient


@dataclass(frozen=True)
class Link:
    """Pulleys and the robot link, eqs. (3), (5), (7)."""

    motor_pulley_radius_m: float  # rho_l
    joint_pulley_radius_m: float  # rho_r
    contact_length_m: float  # h, joint axis to contact point
    joint_inertia_kg_m2: float = 0.0  # J_r (robot static in the paper's simulation)
    joint_damping_Nms_per_rad: float = 0.0  # B_r

    def __post_init__(self):
        _coerce(self, "link", {
            "motor_pulley_radius_m": v.positive,
            "joint_pulley_radius_m": v.positive,
            "contact_length_m": v.positive,
            "joint_inertia_kg_m2": v.nonnegative,
            "joint_damping_Nms_per_rad": v.nonnegative,
        })

    @property
    def force_per_tension(self) -> float:
        """F_ext / T_out = rho_r / h, eq. (3) at rest."""
        return self.joint_pulley_radius_m / self.contact_length_m


@dataclass(frozen=True)
class Environment:
    """What the robot touches at the contact point (``link.contact_length_m`` from the
    joint axis): a spring and a damper, F_ext = c_y T_0 + K x_c + D x_c', with x_c the
    contact's displacement into it (its preload c_y T_0 holds the pretension at rest).
    With an environment the joint (3) moves (``link.joint_inertia_kg_m2`` > 0 then);
    without one (``TSMParams.environment = None``) the distal end is the paper's fixed
    anchor."""

    stiffness_N_per_m: float  # K
    damping_Ns_per_m: float = 0.0  # D

    def __post_init__(self):
        _coerce(self, "environment", {
            "stiffness_N_per_m": v.nonnegative,
            "damping_Ns_per_m": v.nonnegative,
        })


@dataclass(frozen=True)
class Drive:
    """How the motor drives the joint: ``"single"`` (the paper's one tendon) or
    ``"pull_pull"``: two tendons antagonistic on one motor pulley and one joint pulley
    (tendon b from ``tendon_b``, ``route_b``, ``friction_b``, copies of tendon a's where
    absent; :mod:`tsmdob.kernels.pull_pull`)."""

    kind: str = "single"

    def __post_init__(self):
        _coerce(self, "drive", {"kind": lambda n, x: v.choice(n, x, ("single", "pull_pull"))})


@dataclass(frozen=True)
class Controller:
    """PI gains (18) and Q-filter time constant (20), Table 4; the velocity cascade's four
    gains (``cascade_pi``, :mod:`tsmdob.control.cascade`; 0 unless set, written to TOML
    only when set); the LQG servo's weights (``lqg``, :mod:`tsmdob.control.lqg`; 0: the
    module's default, written to TOML only when set); the proximal tension loop's gains
    (``proximal_pi``, :mod:`tsmdob.control.proximal`; both 0: designed by bandwidth, written
    only when set); the proximal cascade's tension gains (``proximal_cascade``,
    :mod:`tsmdob.control.proximal_cascade`, with the speed loop's gains above; both 0: by pole
    placement, written only when set)."""

    proportional_gain_V_per_N: float  # k_P
    integral_gain_V_per_Ns: float  # k_I
    q_time_constant_s: float  # tau
    force_to_speed_proportional_gain_rad_per_Ns: float = 0.0  # K_Pf, speed command per N of force error
    force_to_speed_integral_gain_rad_per_Ns2: float = 0.0  # K_If
    speed_proportional_gain_Vs_per_rad: float = 0.0  # K_Pw, V per rad/s of speed error
    speed_integral_gain_V_per_rad: float = 0.0  # K_Iw
    speed_feedforward_rad_per_N: float = 0.0  # K_ff, speed command per N/s of reference rate
    lqg_integral_weight_per_N2s2: float = 0.0  # q_I of the LQG cost (0: the default)
    lqg_voltage_weight_per_V2: float = 0.0  # rho of the LQG cost (0: the default)
    lqg_process_noise_V: float = 0.0  # the Kalman filter's process noise std at the voltage (0: the default)
    lqg_capstan_ff_fraction: float = 0.0  # lqg's reference input on the capstan's branch, c (0: off)
    lqg_integral_deadband_N: float = 0.0  # lqg's integrator holds while abs(r - F) is at most this, N (0: off)
    proximal_tension_proportional_gain_V_per_N: float = 0.0  # proximal_pi's K_P on T_ref - T_in (0, 0: by bandwidth)
    proximal_tension_integral_gain_V_per_Ns: float = 0.0  # its K_I
    tension_to_speed_proportional_gain_rad_per_Ns: float = 0.0  # proximal_cascade's K_Pt (0, 0: by pole placement)
    tension_to_speed_integral_gain_rad_per_Ns2: float = 0.0  # its K_It
    tension_speed_feedforward_rad_per_N: float = 0.0  # its K_fft, speed command per N/s of T_ref's rate

    def __post_init__(self):
        _coerce(self, "controller", {
            "proportional_gain_V_per_N": v.nonnegative,
            "integral_gain_V_per_Ns": v.nonnegative,
            "q_time_constant_s": v.positive,
            "force_to_speed_proportional_gain_rad_per_Ns": v.nonnegative,
            "force_to_speed_integral_gain_rad_per_Ns2": v.nonnegative,
            "speed_proportional_gain_Vs_per_rad": v.nonnegative,
            "speed_integral_gain_V_per_rad": v.nonnegative,
            "speed_feedforward_rad_per_N": v.nonnegative,
            "lqg_integral_weight_per_N2s2": v.nonnegative,
            "lqg_voltage_weight_per_V2": v.nonnegative,
            "lqg_process_noise_V": v.nonnegative,
            "lqg_capstan_ff_fraction": v.nonnegative,
            "lqg_integral_deadband_N": v.nonnegative,
            "proximal_tension_proportional_gain_V_per_N": v.nonnegative,
            "proximal_tension_integral_gain_V_per_Ns": v.nonnegative,
            "tension_to_speed_proportional_gain_rad_per_Ns": v.nonnegative,
            "tension_to_speed_integral_gain_rad_per_Ns2": v.nonnegative,
            "tension_speed_feedforward_rad_per_N": v.nonnegative,
        })


#: optional groups of TSMParams (None: left out) and their types
OPTIONAL_GROUPS = {"environment": Environment, "drive": Drive, "tendon_b": Tendon, "route_b": SheathRoute,
                   "friction_b": Friction}


@dataclass(frozen=True)
class TSMParams:
    """A complete motor-driven tendon-sheath mechanism with its controller gains."""

    motor: Motor
    tendon: Tendon
    route: SheathRoute
    friction: Friction
    link: Link
    controller: Controller
    #: the environment at the contact (a moving joint), or None: the fixed anchor
    environment: Environment | None = None
    #: the drive (None: the paper's single tendon) and, for a pull-pull drive, tendon b's
    #: sections (None: copies of tendon a's)
    drive: Drive | None = None
    tendon_b: Tendon | None = None
    route_b: SheathRoute | None = None
    friction_b: Friction | None = None
    name: str = field(default="custom", compare=False)

    def __post_init__(self):
        for f in fields(self):
            if f.name == "name":
                continue
            if f.name == "environment":
                if self.environment is not None and not isinstance(self.environment, Environment):
                    raise ValueError(f"environment must be an Environment or None, got "
                                     f"{type(self.environment).__name__}")
                if self.environment is not None and self.link.joint_inertia_kg_m2 <= 0.0:
                    raise ValueError(f"link.joint_inertia_kg_m2 must be > 0 with an [environment] (the joint "
                                     f"moves), got {self.link.joint_inertia_kg_m2!r}")
                continue
            if f.name in OPTIONAL_GROUPS:
                val = getattr(self, f.name)
                if val is not None and not isinstance(val, OPTIONAL_GROUPS[f.name]):
                    raise ValueError(f"{f.name} must be a {OPTIONAL_GROUPS[f.name].__name__} or None, got "
                                     f"{type(val).__name__}")
                continue
            want = f.type if isinstance(f.type, type) else globals()[f.type]
            if not isinstance(getattr(self, f.name), want):
                raise ValueError(
                    f"{f.name} must be a {want.__name__}, got {type(getattr(self, f.name)).__name__}")
        lr, lt = self.route.length_m, self.tendon.length_m
        if not math.isclose(lr, lt, rel_tol=1e-9, abs_tol=0.0):
            raise ValueError(
                f"route length (sum of route.arcs[].length_m) must equal tendon.length_m "
                f"within 1e-9 relative, got {lr!r} against {lt!r}")
        if not self.pull_pull:
            for name in ("tendon_b", "route_b", "friction_b"):
                if getattr(self, name) is not None:
                    raise ValueError(f"[{name}] needs drive.kind = 'pull_pull', got "
                                     f"{'single' if self.drive is None else self.drive.kind!r}")
        else:
            b = self.tendon_b_params
            lr, lt = b.route.length_m, b.tendon.length_m
            if not math.isclose(lr, lt, rel_tol=1e-9, abs_tol=0.0):
                raise ValueError(f"route_b length must equal tendon_b.length_m within 1e-9 relative, got {lr!r} "
                                 f"against {lt!r}")
            if b.friction.model != self.friction.model:
                raise ValueError(f"friction_b.model must equal friction.model ({self.friction.model!r}), got "
                                 f"{b.friction.model!r}")
            if b.tendon.slack != self.tendon.slack:
                raise ValueError(f"tendon_b.slack must equal tendon.slack ({self.tendon.slack!r}), got "
                                 f"{b.tendon.slack!r}")
            if self.environment is not None:
                raise ValueError("a pull-pull drive ties both tendons to the joint as fixed anchors: leave out "
                                 "[environment]")

    @property
    def pull_pull(self) -> bool:
        """Whether the drive is the pull-pull pair."""
        return self.drive is not None and self.drive.kind == "pull_pull"

    @property
    def tendon_b_params(self) -> TSMParams:
        """Tendon b of a pull-pull drive as a single-tendon parameter set (its tendon,
        route and friction, tendon a's where not given; the rest shared)."""
        return dataclasses.replace(self, tendon=self.tendon_b or self.tendon, route=self.route_b or self.route,
                                   friction=self.friction_b or self.friction, drive=None, tendon_b=None,
                                   route_b=None, friction_b=None)

    def replace(self, **groups) -> TSMParams:
        """A copy with whole groups replaced, e.g. ``p.replace(friction=Friction(...))``."""
        return dataclasses.replace(self, **groups)

    # ---- derived quantities -------------------------------------------------
    @property
    def friction_exponent(self) -> float:
        """lambda = mu_c * (total wrap angle), (A13); mu l / r for one arc."""
        return self.friction.coulomb_coefficient * self.route.wrap_rad

    @property
    def segment_wrap_rad(self):
        """Wrap angle phi_i of each segment [(i-1) l/f, i l/f] (l/(r f) for one arc)."""
        f = self.tendon.segments
        dx = self.tendon.segment_length_m
        return np.array([self.route.wrap_between(i * dx, (i + 1) * dx) for i in range(f)])

    @property
    def torque_to_tension_N_per_A(self) -> float:
        """T_in / i_a at stall: eta n_g K_t / rho_l, eq. (4) with theta_l'' = theta_l' = 0."""
        m = self.motor
        return m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A / self.link.motor_pulley_radius_m

    @property
    def beta0(self) -> float:
        """beta_0 = eta n_g rho_r K_t exp(-lambda) / (rho_l h), eq. (17), N/A."""
        return (self.torque_to_tension_N_per_A * math.exp(-self.friction_exponent)
                * self.link.force_per_tension)

    @property
    def alpha1(self) -> float:
        """alpha_1 = L_a, eq. (17)."""
        return self.motor.inductance_H

    @property
    def alpha0(self) -> float:
        """alpha_0 = R_a, eq. (17)."""
        return self.motor.resistance_ohm

    @property
    def dc_gain_N_per_V(self) -> float:
        """P(0) = beta_0 / alpha_0."""
        return self.beta0 / self.alpha0
