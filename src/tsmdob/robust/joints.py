"""Robust-stability checks of the joint loops (issue 27): each joint controller of
:mod:`tsmdob.control.joint_control` closed, in discrete time, with the linear joint-chain
plant over an uncertainty set appropriate to the chain.

**The linear plant** (:func:`joint_linear_model`): the ``joint_dynamic`` model of
:mod:`tsmdob.plant.joints` linearised about rest (joints and motors at 0, every tendon at its
pretension T_0, friction states 0). Each tendon's tension is T_0 + k_j delta_j with
delta = R_m theta - R_q q, so

    J q'' = R_q^T K (R_m theta - R_q q) - B q' - K_env q - D_env q',
    J_m omega' = k_t i - B_m omega - R_m^T K (R_m theta - R_q q),
    L i' = v - R i - k_e omega,

states [q, q', i, theta, omega], input the motor voltages, outputs the joint angles and the
motor angles. That is the ``frictionless`` linearisation (mu_c = 0, or sliding friction with
its constant tension ratio left out); the ``sticking`` one keeps the Dahl states z (one per
tendon) in their presliding regime about z = 0, where the lumped node's E = exp(-phi z) gives
T_p = T_0 + k delta + (T_0 phi / 2) z, T_d = T_0 + k delta - (T_0 phi / 2) z and
z' = sigma (u_p' + u_d') / (2 (1 + sigma T_0 phi / (4 k))): a friction spring along each
sheath (sigma is the Dahl stiffness; mu_c does not enter the presliding slope).

**The loop** (:func:`joint_closed_loop`): the plant discretised with a zero-order hold at the
controller's sample time, the controller's own discrete feedback
(:meth:`~tsmdob.control.joint_control.JointLoopBase.feedback`: the PID per axis exactly as
its ``step`` runs it, the reference at 0) on the joint encoders (``joint_pid``) or the motor
encoders (the motor loops). The inverse hysteresis of ``motor_pid_hysteresis`` and every
loop's feedforward act on the reference, outside the loop: the two motor loops close the same
feedback. The encoders' quantisation and the voltage limit are left out (the loop is linear
while the voltage is not clipped).

**The uncertainty set** (:func:`joint_uncertainty`): the factors of the default box
(:meth:`~tsmdob.robust.uncertainty.PhysicalUncertainty.around` of ``lee2025-real`` and
``lee2025-nominal``, +-``margin``) that the wrist has, as multipliers of the chain's own
values: the motor's K_t, n_g, eta, R_a, L_a; its inertia and damping (``motor_extras``'
+-margin); the sheath's wrap (the box's route radius: phi scales as 1 / radius); the motor
and joint pulleys (the box's rig pulleys, applied to every motor pulley and to every joint
pulley and idler); and, +-``margin``, the tendons' stiffness E A / l and the joints' inertia
and damping. The box's Coulomb coefficient does not enter either linearisation (the
frictionless one has no friction, the presliding slope is sigma's) and its contact length
only an environment, which the wrist has none of.

**The verdict** (:func:`certify_joint_loop`): the discrete closed loop's characteristic
polynomial comes through the matrix exponential of the ZOH, not affine (nor polynomial) in the
physical parameters, so no exact family test (Kharitonov, the Edge Theorem) applies. It is a
sampled check like :func:`tsmdob.robust.structures.sampled_check`'s: every eigenvalue
inside the unit circle on the box's vertices and ``samples`` random draws, in both
linearisations; never a certificate, and it says so ("not certified: checked on N plants").
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np

from ..control.joint_control import JointLoopBase, joint_controller
from ..params import validate as v
from ..params.joints import JointChainParams
from ..plant.joints import JointDynamicPlant
from .certify import Certificate
from .discretise import zoh_batch

__all__ = ["JOINT_FACTORS", "LINEARISATIONS", "JointUncertainty", "joint_uncertainty", "joint_linear_model",
           "joint_plants", "chain_at_factors", "joint_closed_loop", "closed_loop_radius", "certify_joint_loop",
           "JOINT_CHECK_DRAWS"]

#: the factors of the joint chain's uncertainty set (multipliers of the chain's own values)
JOINT_FACTORS = ("efficiency", "gear_ratio", "torque_constant_Nm_per_A", "inductance_H", "resistance_ohm",
                 "motor_inertia_kg_m2", "motor_damping_Nms_per_rad", "wrap_rad", "motor_pulley_radius_m",
                 "joint_pulley_radius_m", "tendon_stiffness_N_per_m", "joint_inertia_kg_m2",
                 "joint_damping_Nms_per_rad", "environment_stiffness")
#: the linearisations of the joint-chain plant about rest
LINEARISATIONS = ("frictionless", "sticking")
#: random plants the check draws beyond the box's vertices
JOINT_CHECK_DRAWS = 500

#: the default box's physical parameters that map onto a joint chain's factors
_BOX_NAMES = {"efficiency": "efficiency", "gear_ratio": "gear_ratio",
              "torque_constant_Nm_per_A": "torque_constant_Nm_per_A", "inductance_H": "inductance_H",
              "resistance_ohm": "resistance_ohm", "route_radius_m": "wrap_rad",
              "motor_pulley_radius_m": "motor_pulley_radius_m", "joint_pulley_radius_m": "joint_pulley_radius_m"}


@dataclass(frozen=True)
class JointUncertainty:
    """A box of multipliers of the chain's own values: ``factors`` maps each of
    :data:`JOINT_FACTORS` it varies to (lower, upper), 0 < lower <= upper; one absent is 1."""

    factors: dict

    def __post_init__(self):
        if not isinstance(self.factors, dict):
            raise ValueError(f"joint uncertainty factors must be a dict of (lower, upper), got {self.factors!r}")
        checked = {}
        for name, bounds in self.factors.items():
            if name not in JOINT_FACTORS:
                raise ValueError(f"joint uncertainty factor must be one of {', '.join(JOINT_FACTORS)}, got {name!r}")
            if not isinstance(bounds, list | tuple) or len(bounds) != 2:
                raise ValueError(f"joint uncertainty factor {name} must be (lower, upper), got {bounds!r}")
            lo = v.positive(f"joint uncertainty factor {name} lower", bounds[0])
            hi = v.positive(f"joint uncertainty factor {name} upper", bounds[1])
            if lo > hi:
                raise ValueError(f"joint uncertainty factor {name} must have lower <= upper, got ({lo!r}, {hi!r})")
            checked[name] = (lo, hi)
        object.__setattr__(self, "factors", checked)

    def vertices(self) -> list[dict]:
        """Every corner of the box (a factor with lower = upper counted once)."""
        names = list(self.factors)
        ranges = [sorted(set(self.factors[n])) for n in names]
        return [dict(zip(names, c, strict=True)) for c in itertools.product(*ranges)]

    def draws(self, samples: int, seed: int = 0) -> list[dict]:
        """``samples`` uniform draws from the box (seeded)."""
        rng = np.random.default_rng(seed)
        names = list(self.factors)
        lo = np.array([self.factors[n][0] for n in names])
        hi = np.array([self.factors[n][1] for n in names])
        return [dict(zip(names, lo + (hi - lo) * rng.random(len(names)), strict=True))
                for _ in range(v.whole("samples", samples, 0))]


def joint_uncertainty(margin: float = 0.1, box=None, *, environment: bool = False) -> JointUncertainty:
    """The joint chain's uncertainty set (module docstring) from the physical box ``box``
    (default: ``PhysicalUncertainty.around(lee2025-real, lee2025-nominal, margin=margin)``):
    each of its intervals that a chain has, divided by the box's base value; the motor's
    inertia and damping, the tendons' stiffness and the joints' inertia and damping
    +-``margin``; with ``environment`` (a chain against springs) the environments' stiffness
    +-``margin`` too."""
    from ..params.presets import load_preset
    from .uncertainty import PhysicalUncertainty, _value

    margin = v.nonnegative("margin", margin)
    if margin >= 1.0:
        raise ValueError(f"margin must be < 1 (a relative half-width), got {margin!r}")
    if box is None:
        box = PhysicalUncertainty.around(load_preset("lee2025-real"), load_preset("lee2025-nominal"), margin=margin)
    if not isinstance(box, PhysicalUncertainty):
        raise ValueError(f"box must be a PhysicalUncertainty, got {type(box).__name__}")
    factors = {}
    for name, factor in _BOX_NAMES.items():
        if name not in box.intervals:
            continue
        lo, hi = box.bounds(name)
        ref = float(_value(box.base, name))
        # the wrap is length / radius: its factor runs the other way
        factors[factor] = (ref / hi, ref / lo) if name == "route_radius_m" else (lo / ref, hi / ref)
    relative = ("motor_inertia_kg_m2", "motor_damping_Nms_per_rad", "tendon_stiffness_N_per_m",
                "joint_inertia_kg_m2", "joint_damping_Nms_per_rad")
    for name in relative + (("environment_stiffness",) if environment else ()):
        factors[name] = (1.0 - margin, 1.0 + margin)
    return JointUncertainty(factors)


def _arrays(plant: JointDynamicPlant) -> dict:
    return {"R_m": plant.R_m, "R_q": plant.R_q, "k": plant.k, "T0": plant.T0, "phi": plant.phi,
            "sigma": plant.sigma, "J": plant.J, "B": plant.B, "K_env": plant.env_stiffness_Nm_per_rad,
            "D_env": plant.env_damping_Nms_per_rad, "L": plant.L, "R": plant.R, "k_emf": plant.k_emf,
            "k_torque": plant.k_torque, "J_m": plant.J_m, "B_m": plant.B_m}


def _scaled(a: dict, f: dict) -> dict:
    g = {n: float(f.get(n, 1.0)) for n in JOINT_FACTORS}
    out = dict(a)
    out["k_torque"] = a["k_torque"] * g["efficiency"] * g["gear_ratio"] * g["torque_constant_Nm_per_A"]
    out["k_emf"] = a["k_emf"] * g["gear_ratio"]
    out["L"] = a["L"] * g["inductance_H"]
    out["R"] = a["R"] * g["resistance_ohm"]
    out["J_m"] = a["J_m"] * g["motor_inertia_kg_m2"]
    out["B_m"] = a["B_m"] * g["motor_damping_Nms_per_rad"]
    out["phi"] = a["phi"] * g["wrap_rad"]
    out["R_m"] = a["R_m"] * g["motor_pulley_radius_m"]
    out["R_q"] = a["R_q"] * g["joint_pulley_radius_m"]
    out["k"] = a["k"] * g["tendon_stiffness_N_per_m"]
    out["J"] = a["J"] * g["joint_inertia_kg_m2"]
    out["B"] = a["B"] * g["joint_damping_Nms_per_rad"]
    out["K_env"] = a["K_env"] * g["environment_stiffness"]
    return out


def _linear(a: dict, sticking: bool):
    Rm, Rq = a["R_m"], a["R_q"]
    nt, nm = Rm.shape
    nj = Rq.shape[1]
    n = 2 * nj + 3 * nm
    q, qd = slice(0, nj), slice(nj, 2 * nj)
    i = slice(2 * nj, 2 * nj + nm)
    th = slice(i.stop, i.stop + nm)
    om = slice(th.stop, th.stop + nm)
    K = np.diag(a["k"])
    # T_d = T0 + K (Rm th - Rq q) - S (Rm th + Rq q), T_p = ... + S (Rm th + Rq q): S the sheaths' presliding
    # springs (module docstring), 0 without friction
    S = np.diag(a["T0"] * a["phi"] * a["sigma"] * a["k"] / (4.0 * a["k"] + a["sigma"] * a["T0"] * a["phi"])) \
        if sticking else np.zeros_like(K)
    A = np.zeros((n, n))
    A[q, qd] = np.eye(nj)
    Jinv, Jminv = 1.0 / a["J"], 1.0 / a["J_m"]
    A[qd, q] = -Jinv[:, None] * (Rq.T @ (K + S) @ Rq) - np.diag(a["K_env"] * Jinv)
    A[qd, qd] = -np.diag((a["B"] + a["D_env"]) * Jinv)
    A[qd, th] = Jinv[:, None] * (Rq.T @ (K - S) @ Rm)
    A[om, q] = Jminv[:, None] * (Rm.T @ (K - S) @ Rq)
    A[om, th] = -Jminv[:, None] * (Rm.T @ (K + S) @ Rm)
    A[om, om] = -np.diag(a["B_m"] * Jminv)
    A[om, i] = np.diag(a["k_torque"] * Jminv)
    A[th, om] = np.eye(nm)
    A[i, i] = -np.diag(a["R"] / a["L"])
    A[i, om] = -np.diag(a["k_emf"] / a["L"])
    Bv = np.zeros((n, nm))
    Bv[i, :] = np.diag(1.0 / a["L"])
    Cq, Cth = np.zeros((nj, n)), np.zeros((nm, n))
    Cq[:, q] = np.eye(nj)
    Cth[:, th] = np.eye(nm)
    # the tensions' deviations from T_0: at the motors T_p (+S) and at the joint T_d (-S)
    Cin, Cout = np.zeros((nt, n)), np.zeros((nt, n))
    Cin[:, q], Cin[:, th] = -(K - S) @ Rq, (K + S) @ Rm
    Cout[:, q], Cout[:, th] = -(K + S) @ Rq, (K - S) @ Rm
    return A, Bv, Cq, Cth, Cin, Cout


def joint_linear_model(params, factors: dict | None = None, linearisation: str = "frictionless", *,
                       tensions: bool = False):
    """(A, B, C_joint, C_motor) of the ``joint_dynamic`` chain linearised about rest
    (module docstring): states [q, q', i_a, theta_m, omega_m], input the motor voltages,
    outputs the joint angles (C_joint) and the motor angles (C_motor); with ``tensions``
    also (C_in, C_out), the tendons' tensions at the motors and at the joint less T_0.
    ``params`` is a :class:`~tsmdob.params.joints.JointChainParams` or its
    ``JointDynamicPlant``; ``factors`` multiply its values (names of :data:`JOINT_FACTORS`)."""
    v.choice("linearisation", linearisation, LINEARISATIONS)
    plant = params if isinstance(params, JointDynamicPlant) else JointDynamicPlant(_chain_params(params))
    for name in factors or {}:
        if name not in JOINT_FACTORS:
            raise ValueError(f"factors must name {', '.join(JOINT_FACTORS)}, got {name!r}")
    out = _linear(_scaled(_arrays(plant), factors or {}), linearisation == "sticking")
    return out if tensions else out[:4]


def _chain_params(params) -> JointChainParams:
    if not isinstance(params, JointChainParams):
        raise ValueError(f"params must be a JointChainParams, got {type(params).__name__}")
    return params


def chain_at_factors(params: JointChainParams, factors: dict) -> JointChainParams:
    """The chain ``params`` with its values multiplied by ``factors`` (names of
    :data:`JOINT_FACTORS`): the plant behind a factor set, to simulate it (its
    :func:`joint_linear_model` is the factor set's). Each motor group (the file's and a
    motor's own), each route (the wrap: every arc's radius divided by the factor), each
    tendon (E), every motor pulley, joint pulley and idler, every joint's J and B."""
    params = _chain_params(params)
    for name in factors:
        if name not in JOINT_FACTORS:
            raise ValueError(f"factors must name {', '.join(JOINT_FACTORS)}, got {name!r}")
    g = {n: float(factors.get(n, 1.0)) for n in JOINT_FACTORS}

    def motor(m):
        if m is None:
            return None
        return dataclasses.replace(
            m, efficiency=m.efficiency * g["efficiency"], gear_ratio=m.gear_ratio * g["gear_ratio"],
            torque_constant_Nm_per_A=m.torque_constant_Nm_per_A * g["torque_constant_Nm_per_A"],
            inductance_H=m.inductance_H * g["inductance_H"], resistance_ohm=m.resistance_ohm * g["resistance_ohm"],
            inertia_kg_m2=m.inertia_kg_m2 * g["motor_inertia_kg_m2"],
            damping_Nms_per_rad=m.damping_Nms_per_rad * g["motor_damping_Nms_per_rad"])

    def route(r):
        if r is None:
            return None
        return dataclasses.replace(r, arcs=tuple(dataclasses.replace(a, radius_m=a.radius_m / g["wrap_rad"])
                                                 for a in r.arcs))

    def tendon(t):
        if t is None:
            return None
        return dataclasses.replace(t, youngs_modulus_Pa=t.youngs_modulus_Pa * g["tendon_stiffness_N_per_m"])

    ch = params.chain
    fj = g["joint_pulley_radius_m"]
    def environment(e):
        if e is None:
            return None
        return dataclasses.replace(e, stiffness_N_per_m=e.stiffness_N_per_m * g["environment_stiffness"])

    joints = tuple(dataclasses.replace(j, inertia_kg_m2=j.inertia_kg_m2 * g["joint_inertia_kg_m2"],
                                       damping_Nms_per_rad=j.damping_Nms_per_rad * g["joint_damping_Nms_per_rad"],
                                       pulley_radius_m=j.pulley_radius_m * fj,
                                       idler_radii_m=tuple(r * fj for r in j.idler_radii_m),
                                       environment=environment(j.environment)) for j in ch.joints)
    motors = tuple(dataclasses.replace(m, pulley_radius_m=m.pulley_radius_m * g["motor_pulley_radius_m"],
                                       motor=motor(m.motor)) for m in ch.motors)
    tendons = tuple(dataclasses.replace(t, tendon=tendon(t.tendon), route=route(t.route)) for t in ch.tendons)
    chain = dataclasses.replace(ch, joints=joints, motors=motors, tendons=tendons)
    return params.replace(chain=chain, motor=motor(params.motor), tendon=tendon(params.tendon),
                          route=route(params.route))


def joint_plants(unc: JointUncertainty, samples: int = JOINT_CHECK_DRAWS, seed: int = 0) -> list[dict]:
    """The factor sets a check runs: the box's vertices, then ``samples`` seeded draws."""
    return unc.vertices() + unc.draws(samples, seed)


#: the ZOH models of the last few (chain, factor sets, T_s, linearisation): they do not depend on
#: the controller, and a check runs every loop of a chain on the same plants
_DISCRETE: dict = {}
_DISCRETE_SIZE = 4


def _discrete_models(plant: JointDynamicPlant, sets: list, T: float, linearisation: str):
    """(Ad, Bd, C_joint, C_motor, C_in, C_out) stacked over the factor ``sets``:
    :func:`joint_linear_model` of each (with its tensions), discretised with a zero-order hold
    at ``T`` (one batched matrix exponential)."""
    key = (repr(plant.params.chain), repr(plant.params.motor), repr(plant.params.tendon),
           repr(plant.params.route), repr(plant.params.friction),
           tuple(tuple(sorted(f.items())) for f in sets), float(T), linearisation)
    if key not in _DISCRETE:
        models = [joint_linear_model(plant, f, linearisation, tensions=True) for f in sets]
        Ad, Bd = zoh_batch(np.array([x[0] for x in models]), np.array([x[1] for x in models]), T)
        if len(_DISCRETE) >= _DISCRETE_SIZE:
            _DISCRETE.pop(next(iter(_DISCRETE)))
        _DISCRETE[key] = (Ad, Bd, *(np.array([x[j] for x in models]) for j in range(2, 6)))
    return _DISCRETE[key]


def joint_closed_loop(ctrl: JointLoopBase, params=None, factors=None, linearisation: str = "frictionless"):
    """The closed loop's state matrix, [plant (ZOH at the controller's T_s); controller]: the
    linear chain (:func:`joint_linear_model` of ``params``, default the chain ``ctrl`` was
    designed on, times ``factors``) with ``ctrl``'s :meth:`~tsmdob.control.joint_control.JointLoopBase.feedback`
    on the encoder it reads. A list of factor dicts gives the matrices stacked."""
    if not isinstance(ctrl, JointLoopBase):
        raise ValueError(f"ctrl must be a joint loop (JointLoopBase), got {type(ctrl).__name__}")
    plant = JointDynamicPlant(ctrl.params if params is None else _chain_params(params))
    many = isinstance(factors, list | tuple)
    sets = list(factors) if many else [factors or {}]
    K = ctrl.feedback()
    Ad, Bd, Cq, Cth, Cin, Cout = _discrete_models(plant, sets, K.sample_time_s, linearisation)
    Cy = {"joint": Cq, "motor": Cth, "motor+tension_in": np.concatenate([Cth, Cin], axis=1),
          "motor+tension_out": np.concatenate([Cth, Cout], axis=1)}[K.measures]
    n, nk = Ad.shape[1], K.A.shape[0]
    Acl = np.zeros((len(sets), n + nk, n + nk))
    Acl[:, :n, :n] = Ad + Bd @ K.D @ Cy
    Acl[:, :n, n:] = Bd @ K.C
    Acl[:, n:, :n] = K.B @ Cy
    Acl[:, n:, n:] = K.A
    return Acl if many else Acl[0]


def closed_loop_radius(ctrl: JointLoopBase, params=None, factors=None,
                       linearisation: str = "frictionless") -> np.ndarray | float:
    """The largest abs(z) of :func:`joint_closed_loop`'s eigenvalues (per factor set for a list):
    below 1 is stable."""
    Acl = joint_closed_loop(ctrl, params, factors, linearisation)
    r = np.abs(np.linalg.eigvals(Acl)).max(axis=-1)
    return r if np.ndim(r) else float(r)


def certify_joint_loop(ctrl, params: JointChainParams | None = None, unc: JointUncertainty | None = None, *,
                       samples: int = JOINT_CHECK_DRAWS, seed: int = 0, sample_time_s: float = 1e-3,
                       **options) -> Certificate:
    """The sampled check of a joint loop (module docstring): ``ctrl`` a loop object or a name
    of :data:`~tsmdob.control.joint_control.JOINT_CONTROLLERS` (built on ``params`` at
    ``sample_time_s`` with ``options``), the plants ``unc``'s vertices and ``samples`` draws
    (default :func:`joint_uncertainty`, with the environments' stiffness for a chain against
    springs), each in both :data:`LINEARISATIONS`. Conditions:
    ``nominal_stable`` (the design chain, both linearisations) and
    ``stable_on_checked_plants``; ``ok`` is always False: "not certified: checked on N plants"."""
    if isinstance(ctrl, str):
        ctrl = joint_controller(ctrl, _chain_params(params), sample_time_s, **options)
    elif options:
        raise ValueError(f"options are for a controller named by a string, got {sorted(options)}")
    if not isinstance(ctrl, JointLoopBase):
        raise ValueError(f"ctrl must be a joint loop or the name of one, got {type(ctrl).__name__}")
    if unc is None:
        unc = joint_uncertainty(environment=bool(np.any(ctrl.plant.env_stiffness_Nm_per_rad > 0.0)))
    if not isinstance(unc, JointUncertainty):
        raise ValueError(f"unc must be a JointUncertainty, got {type(unc).__name__}")
    sets = joint_plants(unc, samples, seed)
    nominal = max(closed_loop_radius(ctrl, params, {}, lin) for lin in LINEARISATIONS)
    radii = {lin: closed_loop_radius(ctrl, params, sets, lin) for lin in LINEARISATIONS}
    worst = max(float(r.max()) for r in radii.values())
    unstable = int(np.sum(np.maximum(*radii.values()) >= 1.0))
    n_pl = len(sets)
    conds = {"nominal_stable": bool(nominal < 1.0), "stable_on_checked_plants": not unstable}
    msg = (f"not certified: checked on {n_pl} plants (the box's {len(unc.vertices())} vertices and "
           f"{n_pl - len(unc.vertices())} random draws, each linearised frictionless and sticking), "
           + (f"all stable (largest |z| = {worst:.6f})" if not unstable else
              f"unstable on {unstable} of them (largest |z| = {worst:.6f})")
           + f"; nominal largest |z| = {nominal:.6f}")
    return Certificate(False, "joint_linear", conds, msg, "sampled_check", plants_checked=n_pl,
                       equivalent=f"{ctrl.name} at T_s = {ctrl.sample_time_s:g} s, ZOH", largest_abs_z=worst)
