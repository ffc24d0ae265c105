"""Uncertainty sets of Assumption 1: plants P = N/D whose coefficients lie in known
intervals, built from intervals of the physical parameters or given directly."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import control
import numpy as np

from ..control.plant_tf import dynamic_model_polys  # re-exported: the model lives with the plant's transfer functions
from ..params import validate as v
from ..params.friction_laws import FRICTION_MODELS, friction_law
from ..params.groups import TSMParams

__all__ = ["Interval", "CoefficientUncertainty", "PhysicalUncertainty", "Assumption1",
           "PHYSICAL_PARAMETERS", "PLANT_PARAMETERS", "first_order_uncertainty", "dynamic_model_polys",
           "with_physical_values", "latin_hypercube"]


@dataclass(frozen=True)
class Interval:
    """A closed interval [lower, upper] of one physical parameter (SI units); ``x in interval`` tests membership."""
    lower: float
    upper: float

    def __post_init__(self):
        lo = v.real("interval.lower", self.lower)
        hi = v.real("interval.upper", self.upper)
        if lo > hi:
            raise ValueError(f"interval is empty: lower {lo!r} > upper {hi!r}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    def __contains__(self, x):
        return self.lower <= x <= self.upper

    @property
    def mid(self):
        """The midpoint (lower + upper)/2."""
        return 0.5 * (self.lower + self.upper)


@dataclass(frozen=True)
class Assumption1:
    """The checks of Assumption 1, each with the numbers behind it."""

    order_ok: bool  # n >= nu >= 1
    leading_denominator_ok: bool  # 0 not in [alpha_n]
    leading_numerator_ok: bool  # 0 not in [beta_{n-nu}]
    n: int
    nu: int
    leading_denominator: tuple[float, float]
    leading_numerator: tuple[float, float]

    @property
    def ok(self):
        """True if every check of Assumption 1 holds."""
        return self.order_ok and self.leading_denominator_ok and self.leading_numerator_ok

    def failures(self) -> list[str]:
        """One sentence per failed check of Assumption 1 (empty if all hold)."""
        out = []
        if not self.order_ok:
            out.append(f"need n >= nu >= 1, got n = {self.n}, nu = {self.nu}")
        if not self.leading_denominator_ok:
            out.append(f"0 lies in the leading denominator interval {self.leading_denominator}")
        if not self.leading_numerator_ok:
            out.append(f"0 lies in the leading numerator interval {self.leading_numerator}")
        return out


@dataclass(frozen=True)
class CoefficientUncertainty:
    """P(s) = (beta_{n-nu} s^{n-nu} + ... + beta_0)/(alpha_n s^n + ... + alpha_0), every
    coefficient in [lower, upper]; arrays highest power first, eq. (10)."""

    num_lower: tuple[float, ...]
    num_upper: tuple[float, ...]
    den_lower: tuple[float, ...]
    den_upper: tuple[float, ...]
    name: str = field(default="", compare=False)

    def __post_init__(self):
        for nm in ("num_lower", "num_upper", "den_lower", "den_upper"):
            vals = tuple(v.real(f"uncertainty.{nm}[{j}]", x) for j, x in enumerate(getattr(self, nm)))
            if not vals:
                raise ValueError(f"uncertainty.{nm} must be non-empty")
            object.__setattr__(self, nm, vals)
        if len(self.num_lower) != len(self.num_upper) or len(self.den_lower) != len(self.den_upper):
            raise ValueError("uncertainty lower and upper bounds must have matching lengths")
        for kind, lo, hi in (("num", self.num_lower, self.num_upper),
                             ("den", self.den_lower, self.den_upper)):
            for j, (a, b) in enumerate(zip(lo, hi, strict=True)):
                if a > b:
                    raise ValueError(f"uncertainty.{kind} interval {j} is empty: lower {a!r} > upper {b!r}")

    @property
    def n(self) -> int:
        """n, the degree of the denominator of eq. (10)."""
        return len(self.den_lower) - 1

    @property
    def nu(self) -> int:
        """nu, the relative degree of eq. (10)."""
        return len(self.den_lower) - len(self.num_lower)

    def assumption1(self) -> Assumption1:
        """The checks of Assumption 1 on this box: n >= nu >= 1, 0 outside [alpha_n] and [beta_{n-nu}]."""
        def excl(lo, hi):
            return not (lo <= 0.0 <= hi)

        return Assumption1(
            order_ok=self.n >= self.nu >= 1,
            leading_denominator_ok=excl(self.den_lower[0], self.den_upper[0]),
            leading_numerator_ok=excl(self.num_lower[0], self.num_upper[0]),
            n=self.n, nu=self.nu,
            leading_denominator=(self.den_lower[0], self.den_upper[0]),
            leading_numerator=(self.num_lower[0], self.num_upper[0]))

    def gain_ratio_bounds(self, Pn: control.TransferFunction) -> tuple[float, float]:
        """Exact range of lim_{s->inf} P/P_n = (beta_lead/alpha_lead)/(nominal ratio) over the set."""
        from ..control.loop import high_frequency_gain, tf_polys

        Nn, Dn = tf_polys(Pn)
        g_n = high_frequency_gain(Nn, Dn)
        cands = [b / a / g_n for b in (self.num_lower[0], self.num_upper[0])
                 for a in (self.den_lower[0], self.den_upper[0])]
        return min(cands), max(cands)

    def contains(self, P: control.TransferFunction, rtol: float = 0.0) -> bool:
        """True if every coefficient of ``P`` lies in its interval (widened by ``rtol`` of each bound)."""
        from ..control.loop import tf_polys

        N, D = tf_polys(P)
        if len(N) != len(self.num_lower) or len(D) != len(self.den_lower):
            return False
        ok = True
        for c, lo, hi in zip(np.concatenate([N, D]), self.num_lower + self.den_lower,
                             self.num_upper + self.den_upper, strict=True):
            ok &= lo - rtol * abs(lo) <= c <= hi + rtol * abs(hi)
        return bool(ok)

    def box(self):
        """(lower, upper) of all coefficients: numerator first, then denominator."""
        return (np.array(self.num_lower + self.den_lower), np.array(self.num_upper + self.den_upper))

    def plant(self, coeffs) -> control.TransferFunction:
        """The plant N/D of a coefficient vector ``coeffs`` (numerator first, highest power first)."""
        c = np.asarray(coeffs, float)
        k = len(self.num_lower)
        return control.tf(c[:k], c[k:])

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` coefficient vectors drawn uniformly from the box, shape (size, number of coefficients)."""
        lo, hi = self.box()
        return lo + (hi - lo) * rng.random((size, lo.size))


#: Physical parameters that an uncertainty set over the first-order model may vary,
#: with where they live in :class:`TSMParams`.
PHYSICAL_PARAMETERS = {
    "efficiency": ("motor", "efficiency"),
    "gear_ratio": ("motor", "gear_ratio"),
    "torque_constant_Nm_per_A": ("motor", "torque_constant_Nm_per_A"),
    "coulomb_coefficient": ("friction", "coulomb_coefficient"),
    "route_radius_m": ("route", "radius"),
    "motor_pulley_radius_m": ("link", "motor_pulley_radius_m"),
    "joint_pulley_radius_m": ("link", "joint_pulley_radius_m"),
    "contact_length_m": ("link", "contact_length_m"),
    "inductance_H": ("motor", "inductance_H"),
    "resistance_ohm": ("motor", "resistance_ohm"),
}
class _PlantParameters(Mapping):
    """The plant parameters a sweep may vary, name: (group, attribute): the pretension, then
    every friction field some law lists in its ``sweep``
    (:data:`tsmdob.params.friction_laws.FRICTION_MODELS`, read on each use, so a law added
    later brings its own)."""

    def _table(self) -> dict:
        table = {"pretension_N": ("tendon", "pretension_N")}
        for law in FRICTION_MODELS.values():
            table.update({name: ("friction", name) for name in law.sweep if name not in table})
        return table

    def __getitem__(self, name):
        return self._table()[name]

    def __iter__(self):
        return iter(self._table())

    def __len__(self):
        return len(self._table())

    def __repr__(self):
        return f"PLANT_PARAMETERS({self._table()!r})"


#: Parameters of the segment plant that the first-order model does not see (the friction
#: law's, the pretension). A sweep varies them when the plant and its nominal differ in
#: them (write the other value in the scenario's ``[nominal]``); they may reach zero.
PLANT_PARAMETERS = _PlantParameters()
# sign of d beta_0 / d parameter (beta_0 = eta n_g rho_r K_t exp(-mu l/r)/(rho_l h))
_BETA_MONOTONE = {"efficiency": 1, "gear_ratio": 1, "torque_constant_Nm_per_A": 1,
                  "coulomb_coefficient": -1, "route_radius_m": 1, "motor_pulley_radius_m": -1,
                  "joint_pulley_radius_m": 1, "contact_length_m": -1}


def _value(p: TSMParams, name: str) -> float:
    group, attr = {**PHYSICAL_PARAMETERS, **PLANT_PARAMETERS}[name]
    if name == "static_coefficient":
        return p.friction.mu_s
    if name == "route_radius_m":
        if len(p.route.arcs) != 1:
            raise ValueError("route_radius_m uncertainty needs a single-arc route")
        return p.route.arcs[0].radius_m
    return getattr(getattr(p, group), attr)


def _varies(name: str, params) -> bool:
    """Whether the parameter sets differ in a plant parameter that the first one's
    friction law uses (mu_s only where some set gives it explicitly)."""
    group, attr = PLANT_PARAMETERS[name]
    if group == "friction" and attr not in friction_law(params[0].friction.model).fields:
        return False
    if name == "static_coefficient" and all(p.friction.static_coefficient is None for p in params):
        return False
    return len({_value(p, name) for p in params}) > 1


@dataclass(frozen=True)
class PhysicalUncertainty:
    """Intervals of the physical parameters behind the first-order model (17).

    ``intervals`` maps names of :data:`PHYSICAL_PARAMETERS` (and of
    :data:`PLANT_PARAMETERS`, which the first-order model does not see) to
    :class:`Interval`; parameters not named keep the value of ``base``. The tendon
    length is fixed.
    """

    base: TSMParams
    intervals: dict

    def __post_init__(self):
        out = {}
        for name, iv in self.intervals.items():
            if name not in PHYSICAL_PARAMETERS and name not in PLANT_PARAMETERS:
                raise ValueError(f"unknown uncertain parameter {name!r} (allowed: "
                                 f"{', '.join([*PHYSICAL_PARAMETERS, *PLANT_PARAMETERS])})")
            iv = iv if isinstance(iv, Interval) else Interval(*iv)
            if name in PLANT_PARAMETERS and iv.lower < 0.0:
                raise ValueError(f"uncertainty.{name} must stay >= 0, got lower bound {iv.lower!r}")
            if name in PHYSICAL_PARAMETERS and iv.lower <= 0.0:
                raise ValueError(f"uncertainty.{name} must stay > 0, got lower bound {iv.lower!r}")
            out[name] = iv
        object.__setattr__(self, "intervals", out)

    @classmethod
    def around(cls, *params: TSMParams, margin: float = 0.1, names=None) -> PhysicalUncertainty:
        """The smallest box holding every given parameter set, widened by ``margin``
        (relative) on each side; efficiency is capped at 1. By default it spans every
        :data:`PHYSICAL_PARAMETERS` entry and the :data:`PLANT_PARAMETERS` entries in
        which the given sets differ."""
        margin = v.nonnegative("margin", margin)
        if names is None:
            names = list(PHYSICAL_PARAMETERS) + [n for n in PLANT_PARAMETERS if _varies(n, params)]
        names = list(names)
        iv = {}
        for name in names:
            vals = [_value(p, name) for p in params]
            lo, hi = min(vals) * (1 - margin), max(vals) * (1 + margin)
            if name == "efficiency":
                hi = min(hi, 1.0)
            iv[name] = Interval(lo, hi)
        return cls(params[0], iv)

    def bounds(self, name) -> tuple[float, float]:
        """(lower, upper) of the physical parameter ``name``; its base value twice if it does not vary."""
        if name in self.intervals:
            return self.intervals[name].lower, self.intervals[name].upper
        val = _value(self.base, name)
        return val, val

    def beta0_bounds(self) -> tuple[float, float]:
        """Exact range of beta_0: it is monotone in each parameter, and they vary independently."""
        lo, hi = {}, {}
        for name, sgn in _BETA_MONOTONE.items():
            a, b = self.bounds(name)
            lo[name], hi[name] = (a, b) if sgn > 0 else (b, a)
        length = self.base.tendon.length_m

        def beta(x):
            lam = x["coulomb_coefficient"] * length / x["route_radius_m"]
            return (x["efficiency"] * x["gear_ratio"] * x["joint_pulley_radius_m"]
                    * x["torque_constant_Nm_per_A"] * math.exp(-lam)
                    / (x["motor_pulley_radius_m"] * x["contact_length_m"]))

        return beta(lo), beta(hi)

    def coefficients(self) -> CoefficientUncertainty:
        """The coefficient box of P(s) = beta_0/(alpha_1 s + alpha_0), eq. (17)."""
        b_lo, b_hi = self.beta0_bounds()
        L, R = self.bounds("inductance_H"), self.bounds("resistance_ohm")
        return CoefficientUncertainty((b_lo,), (b_hi,), (L[0], R[0]), (L[1], R[1]),
                                      name="first-order (17)")

    def values_at(self, u) -> dict:
        """Parameter values at the unit-cube point u (one entry per uncertain parameter)."""
        out = {}
        for name, x in zip(self.intervals, u, strict=True):
            lo, hi = self.bounds(name)
            out[name] = lo + (hi - lo) * float(x)
        return out

    def sample_params(self, rng: np.random.Generator, size: int, method: str = "uniform") -> list:
        """Parameter sets drawn from the box (uniform, or Latin hypercube)."""
        d = len(self.intervals)
        if method == "uniform":
            u = rng.random((size, d))
        elif method == "lhs":
            u = latin_hypercube(rng, size, d)
        else:
            raise ValueError(f"method must be 'uniform' or 'lhs', got {method!r}")
        return [with_physical_values(self.base, self.values_at(row)) for row in u]


def latin_hypercube(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """n points in [0, 1)^d, one in each of the n strata of every coordinate."""
    return (np.argsort(rng.random((n, d)), axis=0) + rng.random((n, d))) / n


def with_physical_values(base: TSMParams, values: dict) -> TSMParams:
    """A copy of ``base`` with the named :data:`PHYSICAL_PARAMETERS` and
    :data:`PLANT_PARAMETERS` set (and, for the dynamic model, ``inertia_kg_m2`` /
    ``damping_Nms_per_rad`` of the motor). Each group is replaced once with all its new
    values; a drawn static coefficient below the drawn Coulomb one is raised to it (the
    LuGre law needs mu_s >= mu_c)."""
    import dataclasses

    from ..params.groups import SheathRoute

    p = base
    by_group: dict[str, dict] = {}
    for name, val in values.items():
        if name == "route_radius_m":
            p = p.replace(route=SheathRoute.single_arc(p.tendon.length_m, val))
            continue
        group, attr = {**PHYSICAL_PARAMETERS, **PLANT_PARAMETERS}.get(name, ("motor", name))
        by_group.setdefault(group, {})[attr] = val
    fr = by_group.get("friction", {})
    if "static_coefficient" in fr:
        fr["static_coefficient"] = max(fr["static_coefficient"],
                                       fr.get("coulomb_coefficient", p.friction.coulomb_coefficient))
    for group, changes in by_group.items():
        p = p.replace(**{group: dataclasses.replace(getattr(p, group), **changes)})
    return p


def first_order_uncertainty(*params: TSMParams, margin: float = 0.1) -> CoefficientUncertainty:
    """Coefficient box of (17) for the physical box around the given parameter sets."""
    return PhysicalUncertainty.around(*params, margin=margin).coefficients()
