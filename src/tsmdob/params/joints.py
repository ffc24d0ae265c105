"""A serial chain of tendon-driven revolute joints (issue 27): the ``[joints]`` table.

The chain is listed from the base outward (joint 0 is the most proximal). Each tendon
leaves one motor's pulley, runs through its own sheath (its ``[tendon]``, ``[route]``
and ``[friction]`` groups, the file's own where absent), wraps idler pulleys on joints
proximal to the one it ends on, and terminates on that joint's pulley.

Sign conventions (the routing, from which :mod:`tsmdob.routing` derives the coupling):

* ``motor_side`` sigma_j = +1: the motor's positive turn winds tendon j onto its pulley
  (pulls it); -1: pays it out.
* ``side`` s = +1 at the joint it ends on: its tension turns that joint positive (a
  positive turn of the joint lets the tendon off, shortening its path); -1: negative.
  A wrap on an idler has the same meaning for the idler's joint.

A joint's idlers (``idler_radii_m``) are free pulleys on its axis; a wrap names the joint,
the side and the idler (its index in that joint's list).

TOML::

    [joints]
    [[joints.joint]]
    name = "pitch"
    inertia_kg_m2 = 2e-6
    damping_Nms_per_rad = 4e-3
    pulley_radius_m = 0.003
    idler_radii_m = [0.002]
    [[joints.motor]]
    name = "m_pitch"
    pulley_radius_m = 0.01
    [[joints.tendon]]
    name = "pitch_a"
    motor = "m_pitch"
    motor_side = 1
    joint = "pitch"
    side = 1
    [[joints.tendon]]
    name = "grip_a"
    motor = "m_grip"
    motor_side = 1
    joint = "grip"
    side = 1
    wraps = [{ joint = "pitch", side = 1 }]
    [joints.tendon.friction]       # this tendon's own friction (the file's [friction] otherwise)
    coulomb_coefficient = 0.1
    dahl_stiffness_per_m = 2e7
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import MISSING, dataclass, field, fields

from . import validate as v
from .groups import Environment, Friction, Motor, SheathRoute, Tendon, _coerce
from .presets import load_preset
from .toml_io import ConfigError, _group_from_table, _route

__all__ = ["Joint", "JointMotor", "IdlerWrap", "JointTendon", "JointChain", "JointChainParams", "planar_wrist",
           "joint_chain_params_from_dict", "joint_chain_params_to_dict", "JOINT_SECTIONS"]


def _side(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) not in (-1, 1):
        raise ValueError(f"{name} must be 1 or -1, got {v.shown(value)}")
    return int(value)


def _name(name: str, value) -> str:
    if not isinstance(value, str) or not value or not value.replace("_", "").isalnum():
        raise ValueError(f"{name} must be a non-empty name of letters, digits and _, got {v.shown(value)}")
    return value


def _optional(cls, group: str):
    def rule(name, value):
        if value is not None and not isinstance(value, cls):
            raise ValueError(f"{name} must be a {cls.__name__} or None, got {type(value).__name__}")
        return value
    return rule


@dataclass(frozen=True)
class Joint:
    """One revolute joint of the chain: J_k q_k'' + B_k q_k' = sum_j s_jk r_jk T_j - tau_env,k."""

    name: str
    inertia_kg_m2: float  # J_k, about the joint's own axis (the chain's inertia coupling is not modelled)
    pulley_radius_m: float  # r_k, the pulley its own tendons terminate on
    damping_Nms_per_rad: float = 0.0  # B_k
    #: radii of the free idler pulleys on this joint's axis that distal tendons wrap, m
    idler_radii_m: tuple[float, ...] = ()
    #: a joint encoder's counts per revolution (None: no encoder channel)
    encoder_counts: int | None = None
    #: h_k, joint axis to contact point (only with ``environment``), m
    contact_length_m: float = 0.0
    #: what the link touches at the contact: tau_env = h (K h q + D h q'), tsmdob's Environment
    environment: Environment | None = None

    def __post_init__(self):
        where = f"joints.joint[{self.name!r}]" if isinstance(self.name, str) else "joints.joint[]"
        radii = self.idler_radii_m
        if isinstance(radii, list | tuple):
            radii = tuple(v.positive(f"{where}.idler_radii_m[{i}]", r) for i, r in enumerate(radii))
        else:
            raise ValueError(f"{where}.idler_radii_m must be a list of radii in m, got {v.shown(radii)}")
        object.__setattr__(self, "idler_radii_m", radii)
        env = self.environment
        if isinstance(env, dict):
            env = _group_from_table(Environment, env, f"{where}.environment")
            object.__setattr__(self, "environment", env)
        _coerce(self, where, {
            "name": _name, "inertia_kg_m2": v.positive, "pulley_radius_m": v.positive,
            "damping_Nms_per_rad": v.nonnegative, "idler_radii_m": lambda n, x: x,
            "encoder_counts": lambda n, x: None if x is None else v.whole(n, x, 1),
            "contact_length_m": v.nonnegative, "environment": _optional(Environment, where),
        })
        if self.environment is not None and self.contact_length_m <= 0.0:
            raise ValueError(f"{where}.contact_length_m must be > 0 with an environment, got "
                             f"{self.contact_length_m!r}")


@dataclass(frozen=True)
class JointMotor:
    """One motor of the chain: its pulley and, optionally, its own motor group."""

    name: str
    pulley_radius_m: float  # rho_m
    motor: Motor | None = None  # None: the file's [motor]

    def __post_init__(self):
        where = f"joints.motor[{self.name!r}]" if isinstance(self.name, str) else "joints.motor[]"
        if isinstance(self.motor, dict):
            object.__setattr__(self, "motor", _group_from_table(Motor, self.motor, f"{where}.motor"))
        _coerce(self, where, {"name": _name, "pulley_radius_m": v.positive, "motor": _optional(Motor, where)})


@dataclass(frozen=True)
class IdlerWrap:
    """A tendon's wrap on an idler of a proximal joint, on side ``side`` (module docstring)."""

    joint: str
    side: int
    idler: int = 0  # index into that joint's idler_radii_m

    def __post_init__(self):
        _coerce(self, "joints.tendon[].wraps[]", {
            "joint": _name, "side": _side, "idler": lambda n, x: v.whole(n, x, 0)})


@dataclass(frozen=True)
class JointTendon:
    """One tendon: its motor, its sheath (tsmdob's groups, the file's own where None), the
    joint it ends on and its routing."""

    name: str
    motor: str  # the JointMotor's name
    motor_side: int  # sigma_j
    joint: str  # the Joint it terminates on
    side: int  # s_j at that joint
    wraps: tuple[IdlerWrap, ...] = ()
    tendon: Tendon | None = None
    route: SheathRoute | None = None
    friction: Friction | None = None

    def __post_init__(self):
        where = f"joints.tendon[{self.name!r}]" if isinstance(self.name, str) else "joints.tendon[]"
        wraps = self.wraps
        if not isinstance(wraps, list | tuple):
            raise ValueError(f"{where}.wraps must be a list of {{joint, side, idler}} tables, got {v.shown(wraps)}")
        checked = []
        for i, w in enumerate(wraps):
            if isinstance(w, dict):
                w = _group_from_table(IdlerWrap, w, f"{where}.wraps[{i}]")
            if not isinstance(w, IdlerWrap):
                raise ValueError(f"{where}.wraps[{i}] must be an IdlerWrap, got {w!r}")
            checked.append(w)
        object.__setattr__(self, "wraps", tuple(checked))
        for key, cls in (("tendon", Tendon), ("friction", Friction)):
            if isinstance(getattr(self, key), dict):
                object.__setattr__(self, key, _group_from_table(cls, getattr(self, key), f"{where}.{key}"))
        if isinstance(self.route, dict):
            object.__setattr__(self, "route", _route(self.route, f"{where}.route"))
        _coerce(self, where, {
            "name": _name, "motor": _name, "motor_side": _side, "joint": _name, "side": _side,
            "wraps": lambda n, x: x, "tendon": _optional(Tendon, where), "route": _optional(SheathRoute, where),
            "friction": _optional(Friction, where)})


def _unique(kind: str, items) -> dict:
    out = {}
    for it in items:
        if it.name in out:
            raise ValueError(f"joints.{kind} names must be unique, got {it.name!r} twice")
        out[it.name] = it
    return out


@dataclass(frozen=True)
class JointChain:
    """The serial chain: joints from the base outward, the motors, the tendons.

    Checked: names unique and known; a wrap only on a joint proximal to the tendon's own,
    at most once per idler, on an idler the joint has; every joint pulled both ways by a
    tendon ending on it (s = +1 and s = -1); every motor drives at least one tendon."""

    joints: tuple[Joint, ...]
    motors: tuple[JointMotor, ...]
    tendons: tuple[JointTendon, ...]

    def __post_init__(self):
        for kind, cls in (("joints", Joint), ("motors", JointMotor), ("tendons", JointTendon)):
            items = getattr(self, kind)
            if not isinstance(items, list | tuple) or not items:
                raise ValueError(f"joints.{kind[:-1]} must list at least one {cls.__name__}, got {v.shown(items)}")
            for i, it in enumerate(items):
                if not isinstance(it, cls):
                    raise ValueError(f"joints.{kind[:-1]}[{i}] must be a {cls.__name__}, got {type(it).__name__}")
            object.__setattr__(self, kind, tuple(items))
        joints = _unique("joint", self.joints)
        motors = _unique("motor", self.motors)
        _unique("tendon", self.tendons)
        order = {name: k for k, name in enumerate(joints)}
        for t in self.tendons:
            where = f"joints.tendon[{t.name!r}]"
            if t.motor not in motors:
                raise ValueError(f"{where}.motor must name a joints.motor ({', '.join(motors)}), got {t.motor!r}")
            if t.joint not in joints:
                raise ValueError(f"{where}.joint must name a joints.joint ({', '.join(joints)}), got {t.joint!r}")
            seen = set()
            for i, w in enumerate(t.wraps):
                if w.joint not in joints or order[w.joint] >= order[t.joint]:
                    proximal = [n for n in joints if order[n] < order[t.joint]]
                    raise ValueError(f"{where}.wraps[{i}].joint must name a joint proximal to {t.joint!r} "
                                     f"({', '.join(proximal) or 'none'}), got {w.joint!r}")
                if w.idler >= len(joints[w.joint].idler_radii_m):
                    raise ValueError(f"{where}.wraps[{i}].idler must be < {len(joints[w.joint].idler_radii_m)} "
                                     f"(the idlers of joint {w.joint!r}), got {w.idler!r}")
                if (w.joint, w.idler) in seen:
                    raise ValueError(f"{where}.wraps must wrap each idler once, got {w.joint!r} idler {w.idler} twice")
                seen.add((w.joint, w.idler))
        for name in joints:
            sides = {t.side for t in self.tendons if t.joint == name}
            if sides != {-1, 1}:
                raise ValueError(f"joints.joint[{name!r}] must be pulled both ways by tendons ending on it "
                                 f"(side = 1 and side = -1), got sides {sorted(sides)}")
        for name in motors:
            if not any(t.motor == name for t in self.tendons):
                raise ValueError(f"joints.motor[{name!r}] must drive at least one tendon, got none")

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints' names, proximal first."""
        return tuple(j.name for j in self.joints)

    @property
    def motor_names(self) -> tuple[str, ...]:
        """The motors' names, in their order."""
        return tuple(m.name for m in self.motors)

    @property
    def tendon_names(self) -> tuple[str, ...]:
        """The tendons' names, in their order."""
        return tuple(t.name for t in self.tendons)

    def joint_index(self, name: str) -> int:
        """The position of the joint ``name`` in the chain (ValueError if unknown)."""
        return self.joint_names.index(name)

    def motor_index(self, name: str) -> int:
        """The position of the motor ``name`` (ValueError if unknown)."""
        return self.motor_names.index(name)


@dataclass(frozen=True)
class JointChainParams:
    """A joint chain with the groups its motors and tendons default to (the file's
    ``[motor]``, ``[tendon]``, ``[route]``, ``[friction]``)."""

    chain: JointChain
    motor: Motor
    tendon: Tendon
    route: SheathRoute
    friction: Friction
    name: str = field(default="custom", compare=False)

    def __post_init__(self):
        for f in fields(self):
            if f.name == "name":
                continue
            want = {"chain": JointChain, "motor": Motor, "tendon": Tendon, "route": SheathRoute,
                    "friction": Friction}[f.name]
            if not isinstance(getattr(self, f.name), want):
                raise ValueError(f"{f.name} must be a {want.__name__}, got {type(getattr(self, f.name)).__name__}")
        for j, t in enumerate(self.chain.tendons):
            tendon, route, _ = self.tendon_groups(j)
            if not math.isclose(route.length_m, tendon.length_m, rel_tol=1e-9, abs_tol=0.0):
                raise ValueError(f"joints.tendon[{t.name!r}]: route length must equal tendon.length_m within 1e-9 "
                                 f"relative, got {route.length_m!r} against {tendon.length_m!r}")

    def tendon_groups(self, j: int) -> tuple[Tendon, SheathRoute, Friction]:
        """Tendon ``j``'s (Tendon, SheathRoute, Friction): its own, the file's where it has none."""
        t = self.chain.tendons[j]
        return t.tendon or self.tendon, t.route or self.route, t.friction or self.friction

    def motor_group(self, m: int) -> Motor:
        """Motor ``m``'s Motor group: its own, or the file's."""
        return self.chain.motors[m].motor or self.motor

    def replace(self, **groups) -> JointChainParams:
        """A copy with whole groups replaced."""
        return dataclasses.replace(self, **groups)


#: the sections of a joint-chain file
JOINT_SECTIONS = ("motor", "tendon", "route", "friction", "joints")
_CHAIN_KEYS = {"joint": Joint, "motor": JointMotor, "tendon": JointTendon}


def _items(cls, rows, where):
    if not isinstance(rows, list):
        raise ConfigError(f"{where} must be an array of tables ([[{where}]]), got {rows!r}")
    return tuple(_group_from_table(cls, r, f"{where}[{i}]") for i, r in enumerate(rows))


def joint_chain_params_from_dict(data: dict, *, source: str = "config", name: str = "custom",
                                 extra_sections: tuple[str, ...] = ()) -> JointChainParams:
    """Build :class:`JointChainParams` from a dict shaped like the TOML file (strict keys;
    ``extra_sections`` are left for the caller, e.g. ``simulation``)."""
    try:
        allowed = (*JOINT_SECTIONS, *extra_sections)
        unknown = sorted(set(data) - set(allowed))
        if unknown:
            raise ConfigError(f"unknown section [{unknown[0]}] (allowed: {', '.join(allowed)})")
        for sec in JOINT_SECTIONS:
            if sec not in data:
                raise ConfigError(f"missing section [{sec}]")
        tab = v.table_of("joints", data["joints"], _CHAIN_KEYS)
        for key in _CHAIN_KEYS:
            if key not in tab:
                raise ConfigError(f"missing key joints.{key} (an array of tables, [[joints.{key}]])")
        chain = JointChain(**{f"{k}s": _items(cls, tab[k], f"joints.{k}") for k, cls in _CHAIN_KEYS.items()})
        groups = {sec: _group_from_table(cls, data[sec], sec)
                  for sec, cls in (("motor", Motor), ("tendon", Tendon), ("friction", Friction))}
        return JointChainParams(chain=chain, route=_route(data["route"], "route"), name=name, **groups)
    except ValueError as exc:
        if isinstance(exc, ConfigError) and str(exc).startswith(source):
            raise
        raise ConfigError(f"{source}: {exc}") from None


def _row(obj) -> dict:
    """A dataclass as a TOML table, optional fields left out at their defaults."""
    out = {}
    for f in fields(obj):
        x = getattr(obj, f.name)
        if f.default is not MISSING and x == f.default:
            continue
        if isinstance(x, Tendon | Friction | Motor | Environment):
            x = _row(x)
        elif isinstance(x, SheathRoute):
            x = {"arcs": [{"length_m": a.length_m, "radius_m": a.radius_m} for a in x.arcs]}
        elif isinstance(x, tuple):
            x = [_row(w) if isinstance(w, IdlerWrap) else w for w in x]
        out[f.name] = x
    return out


def joint_chain_params_to_dict(params: JointChainParams) -> dict:
    """``params`` as a dict of TOML tables (inverse of :func:`joint_chain_params_from_dict`)."""
    out = {sec: _row(getattr(params, sec)) for sec in ("motor", "tendon", "friction")}
    out["route"] = {"arcs": [{"length_m": a.length_m, "radius_m": a.radius_m} for a in params.route.arcs]}
    ch = params.chain
    out["joints"] = {"joint": [_row(j) for j in ch.joints], "motor": [_row(m) for m in ch.motors],
                     "tendon": [_row(t) for t in ch.tendons]}
    return {k: out[k] for k in JOINT_SECTIONS}


def planar_wrist(*, pretension_N: float = 5.0, coulomb_coefficient: float | None = None,
                 name: str = "planar_wrist") -> JointChainParams:
    """A 2-DOF wrist, pitch then grip about parallel axes, 2 motors x 2 tendons (pull-pull
    pairs): the grip pair wraps the pitch joint's idler on opposite sides, so the pitch
    motion drives the grip (q_grip = rho (theta_grip - r_i q_pitch / rho) / r_grip).

    Motor, tendon, route and friction are Table 2-3's (``lee2025-real``): E A = 2e5 N over
    0.2 m (k_e = 1e6 N/m), one arc of wrap pi/2, Dahl mu_c = 0.15 (``coulomb_coefficient``
    overrides it; 0: frictionless), tension-only tendons at ``pretension_N``. Pulleys: motors
    rho = 10 mm (Table 3's rho_l), pitch 4 mm with a 3 mm idler, grip 3 mm. Joints: J = 2e-6
    kg m^2 (about 2 g at 3 cm) and B = 5e-3 N m s/rad, which damps the tendon-joint mode
    (2 k_e r^2 / J)^(1/2), about 4000 rad/s on the pitch, to zeta ~ 0.3."""
    real = load_preset("lee2025-real")
    tendon = dataclasses.replace(real.tendon, pretension_N=pretension_N, slack=True)
    friction = real.friction if coulomb_coefficient is None else \
        dataclasses.replace(real.friction, coulomb_coefficient=coulomb_coefficient)
    joints = (Joint("pitch", inertia_kg_m2=2e-6, pulley_radius_m=0.004, damping_Nms_per_rad=5e-3,
                    idler_radii_m=(0.003,), encoder_counts=4096),
              Joint("grip", inertia_kg_m2=2e-6, pulley_radius_m=0.003, damping_Nms_per_rad=5e-3,
                    encoder_counts=4096))
    motors = (JointMotor("m_pitch", 0.01), JointMotor("m_grip", 0.01))
    tendons = (JointTendon("pitch_a", "m_pitch", 1, "pitch", 1),
               JointTendon("pitch_b", "m_pitch", -1, "pitch", -1),
               JointTendon("grip_a", "m_grip", 1, "grip", 1, wraps=(IdlerWrap("pitch", 1),)),
               JointTendon("grip_b", "m_grip", -1, "grip", -1, wraps=(IdlerWrap("pitch", -1),)))
    return JointChainParams(JointChain(joints, motors, tendons), motor=real.motor, tendon=tendon,
                            route=real.route, friction=friction, name=name)
