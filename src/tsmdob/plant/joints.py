"""Tendon-driven joint chains (issue 27): the motors, one lumped tendon-sheath per tendon
and the joints, as numpy right-hand sides for ``solve_ivp`` (and, for ``joint_dynamic``, the
same equations compiled: :meth:`JointDynamicPlant.compiled_rhs_factory`).

The routing (:mod:`tsmdob.routing`) gives each tendon's take-up at the motor,
u_p = (R_m theta_m)_j, and at the joints, u_d = (R_q q)_j; its elongation is
delta_j = u_p - u_d (the l_j of the routing).

**The lumped tendon-sheath** (one friction node per tendon). The tendon is two springs
of stiffness 2 k_e in series (k_e = E A / l: the whole tendon's end-to-end stiffness),
joined at a massless node x that carries the whole route's wrap phi (A7) and slides in
the sheath against the Dahl law of :mod:`tsmdob.kernels.friction` (the paper's (21),
z' = sigma (x' - z abs(x') / mu_c), x positive toward the motor). The node's balance is
the capstan (A6) over the whole wrap, T_d = T_p exp(-phi z): in steady sliding
z = +/- mu_c and T_out = T_in exp(-+ lambda), lambda = mu_c phi (A13), exactly. With
T_p = T_0 + 2 k_e (u_p - x) and T_d = T_0 + 2 k_e (x - u_d) the node drops out:

    T_p = 2 (T_0 + k_e delta) / (1 + E),  T_d = E T_p,  E = exp(-phi z),

and the node's speed, from differentiating x = u_p - (T_p - T_0) / (2 k_e),

    x' = w / (1 + beta a),  w = (E u_p' + u_d') / (1 + E),  beta = T_p phi E / (2 k_e (1 + E)),
    z' = a x',  a = sigma (1 - z sgn(w) / mu_c)

(beta, a >= 0, so sgn x' = sgn w: no case to solve). The state is one z per tendon. Why
lumped: it keeps the capstan ratio and the Dahl hysteresis of tsmdob's chain with no
tendon-mass modes (a segment chain's highest mode is near 1e6 rad/s, which makes
seconds of a wrist's motion cost minutes under ``solve_ivp``). What it does not keep:
the distribution of the slip along the sheath, so its dead band is not (A15)'s
distributed backlash, and the tendon's strain damping (its time constant
``damping_Ns`` / (E A) is ~40 ps for Table 2) and mass are left out. Only the Dahl law
is lumped so far (``friction.model = "dahl"``; mu_c = 0 is frictionless); a tension-only
tendon (``tendon.slack``) carries no tension when T_0 + k_e delta <= 0 and its node
then stays where it is (z' = 0). ``tendon.segments`` is not used.

**The joints**: J_k q_k'' + B_k q_k' = (R_q^T T_d)_k - h_k (K h_k q_k + D h_k q_k') with
the optional environment of joint k (tsmdob's ``Environment`` at ``contact_length_m``).
Each joint's inertia is about its own axis (the links' inertia coupling, a serial
chain's off-diagonal mass matrix, is not modelled).

**The motors**: ``joint_angle`` takes the motor angles as the input (each motor follows
its commanded motion, the stiff-motor limit); ``joint_dynamic`` gives each motor the
electrics (1) and the shaft (2): L_a i' + R_a i = v - K_e n_g omega,
J_tot omega' + B_tot omega = eta n_g K_t i - (R_m^T T_p)_m.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, final

import numpy as np

from ..params.joints import JointChainParams
from ..routing import joint_matrix, motor_matrix

__all__ = ["JointChainModel", "JointAnglePlant", "JointDynamicPlant", "JointLayout", "JOINT_MODELS",
           "joint_model", "register_joint_model", "lumped_tendon_np"]


@dataclass(frozen=True)
class JointLayout:
    """y = [q (joints), q' (joints), z (tendons), then with motor dynamics i_a, theta_m, omega_m (motors)]."""

    n_joints: int
    n_tendons: int
    n_motors: int
    motor_states: bool

    @property
    def q(self):
        """Slice of the joint angles q_k, rad."""
        return slice(0, self.n_joints)

    @property
    def qd(self):
        """Slice of the joint rates q_k', rad/s."""
        return slice(self.n_joints, 2 * self.n_joints)

    @property
    def z(self):
        """Slice of the tendons' lumped Dahl friction states (dimensionless)."""
        return slice(2 * self.n_joints, 2 * self.n_joints + self.n_tendons)

    @property
    def _m(self):
        return 2 * self.n_joints + self.n_tendons

    @property
    def i(self):
        """Slice of the motors' armature currents, A (voltage-driven chains)."""
        return slice(self._m, self._m + self.n_motors)

    @property
    def theta(self):
        """Slice of the motor pulley angles, rad (voltage-driven chains)."""
        return slice(self._m + self.n_motors, self._m + 2 * self.n_motors)

    @property
    def omega(self):
        """Slice of the motor pulley rates, rad/s (voltage-driven chains)."""
        return slice(self._m + 2 * self.n_motors, self._m + 3 * self.n_motors)

    @property
    def size(self):
        """The state vector's length."""
        return self._m + (3 * self.n_motors if self.motor_states else 0)


def lumped_tendon_np(delta, u_p_rate, u_d_rate, z, *, k, T0, phi, mu_c, sigma, tension_only):
    """(T_p, T_d, z') of the lumped tendon-sheath (module docstring), any shapes that broadcast.

    delta, m: elongation u_p - u_d; u_p_rate, u_d_rate, m/s; z: the node's Dahl state;
    k = E A / l, N/m; T0, N; phi, rad; mu_c; sigma, 1/m."""
    delta, z = np.asarray(delta, float), np.asarray(z, float)
    E = np.exp(-phi * z)
    base = T0 + k * delta
    Tp = 2.0 * base / (1.0 + E)
    w = (E * u_p_rate + u_d_rate) / (1.0 + E)
    beta = Tp * phi * E / (2.0 * k * (1.0 + E))
    mu = np.asarray(mu_c, float)
    a = np.where(mu > 0.0, sigma * (1.0 - z * np.sign(w) / np.where(mu > 0.0, mu, 1.0)), 0.0)
    zdot = a * w / (1.0 + beta * a)
    if tension_only is not False:
        slack = np.asarray(tension_only, bool) & (base <= 0.0)
        Tp = np.where(slack, 0.0, Tp)
        zdot = np.where(slack, 0.0, zdot)
    return Tp, E * Tp, zdot


class JointChainModel(ABC):
    """A joint chain's plant (abstract): the routing, the lumped tendons and the joints.
    A concrete model says what drives the motors (:attr:`input_kind`)."""

    name: ClassVar[str]
    #: what the input signal is: "motor_angle" (rad, with its rate) or "voltage" (V)
    input_kind: ClassVar[str]
    motor_states: ClassVar[bool]
    channels: ClassVar[dict]

    def __init__(self, params: JointChainParams):
        if not isinstance(params, JointChainParams):
            raise ValueError(f"params must be a JointChainParams, got {type(params).__name__}")
        self.params = params
        ch = params.chain
        self.R_m, self.R_q = motor_matrix(ch), joint_matrix(ch)
        tendons = [params.tendon_groups(j) for j in range(len(ch.tendons))]
        for j, (_, _, fr) in enumerate(tendons):
            if fr.model != "dahl":
                raise ValueError(f"joints.tendon[{ch.tendons[j].name!r}]: the lumped tendon-sheath models "
                                 f"friction.model = 'dahl' only (mu_c = 0 for none), got {fr.model!r}")
        self.k = np.array([t.axial_stiffness_N / t.length_m for t, _, _ in tendons])
        self.T0 = np.array([t.pretension_N for t, _, _ in tendons])
        self.phi = np.array([r.wrap_rad for _, r, _ in tendons])
        self.mu_c = np.array([f.coulomb_coefficient for _, _, f in tendons])
        self.sigma = np.array([f.dahl_stiffness_per_m for _, _, f in tendons])
        self.tension_only = np.array([t.slack for t, _, _ in tendons])
        self.J = np.array([j.inertia_kg_m2 for j in ch.joints])
        self.B = np.array([j.damping_Nms_per_rad for j in ch.joints])
        h = np.array([j.contact_length_m for j in ch.joints])
        K = np.array([0.0 if j.environment is None else j.environment.stiffness_N_per_m for j in ch.joints])
        D = np.array([0.0 if j.environment is None else j.environment.damping_Ns_per_m for j in ch.joints])
        self.env_stiffness_Nm_per_rad, self.env_damping_Nms_per_rad = K * h * h, D * h * h

    def __repr__(self):
        return f"{type(self).__name__}({self.params.name!r})"

    def layout(self) -> JointLayout:
        """The state layout of this chain (:class:`JointLayout`)."""
        ch = self.params.chain
        return JointLayout(len(ch.joints), len(ch.tendons), len(ch.motors), self.motor_states)

    def rest_state(self) -> np.ndarray:
        """Everything at rest: joints at 0, tendons at their pretension, friction states 0."""
        return np.zeros(self.layout().size)

    def tendon_forces(self, q, qd, z, theta, omega):
        """(T_p, T_d, z', delta) of every tendon at joint angles/rates q, qd, friction states
        z and motor angles/rates theta, omega (shapes (..., n))."""
        q, qd, th, om = (np.asarray(a, float) for a in (q, qd, theta, omega))
        delta = th @ self.R_m.T - q @ self.R_q.T
        Tp, Td, zdot = lumped_tendon_np(delta, om @ self.R_m.T, qd @ self.R_q.T, z, k=self.k, T0=self.T0,
                                        phi=self.phi, mu_c=self.mu_c, sigma=self.sigma,
                                        tension_only=self.tension_only)
        return Tp, Td, zdot, delta

    def joint_accelerations(self, q, qd, Td):
        """q'' of the joints under the distal tensions T_d."""
        tau = Td @ self.R_q - self.B * qd - self.env_stiffness_Nm_per_rad * q - self.env_damping_Nms_per_rad * qd
        return tau / self.J

    @abstractmethod
    def motor_motion(self, t, y, signal):
        """(motor angles [rad], motor rates [rad/s]) at time t and state y."""
        """(theta_m, omega_m) at time t and state y under the input ``signal``."""

    @abstractmethod
    def motor_rates(self, t, y, signal, Tp, dy):
        """Write the motors' own state derivatives into ``dy`` (None when the motions are given)."""
        """Write the motor states' rates into dy (nothing without motor states)."""

    def rhs_factory(self, signal):
        """f(t, y) for ``solve_ivp`` under the input ``signal`` (an object with ``value(t)``
        and, for motor angles, ``rate(t)``, arrays over the motors)."""
        lay = self.layout()

        def rhs(t, y):
            q, qd, z = y[lay.q], y[lay.qd], y[lay.z]
            th, om = self.motor_motion(t, y, signal)
            Tp, Td, zdot, _ = self.tendon_forces(q, qd, z, th, om)
            dy = np.empty_like(y)
            dy[lay.q] = qd
            dy[lay.qd] = self.joint_accelerations(q, qd, Td)
            dy[lay.z] = zdot
            self.motor_rates(t, y, signal, Tp, dy)
            return dy

        return rhs


@final
class JointAnglePlant(JointChainModel):
    """A joint chain driven by commanded motor angles (the motors are stiff: each follows its motion)."""

    name = "joint_angle"
    input_kind = "motor_angle"
    motor_states = False
    channels = {"time": "s", "joint_angle": "rad", "joint_rate": "rad/s", "motor_angle": "rad",
                "motor_rate": "rad/s", "tension_in": "N", "tension_out": "N", "elongation": "m",
                "friction_state": "-", "joint_encoder": "rad"}

    def motor_motion(self, t, y, signal):
        """(motor angles [rad], motor rates [rad/s]) at time t and state y."""
        return np.asarray(signal.value(t), float), np.asarray(signal.rate(t), float)

    def motor_rates(self, t, y, signal, Tp, dy):
        """Write the motors' own state derivatives into ``dy`` (None when the motions are given)."""
        return None


@final
class JointDynamicPlant(JointChainModel):
    """A joint chain whose motors are driven by voltages: each motor's electrics (1) and shaft (2)."""

    name = "joint_dynamic"
    input_kind = "voltage"
    motor_states = True
    channels = {**JointAnglePlant.channels, "current": "A", "voltage": "V"}

    def __init__(self, params: JointChainParams):
        super().__init__(params)
        motors = [params.motor_group(m) for m in range(len(params.chain.motors))]
        self.L = np.array([m.inductance_H for m in motors])
        self.R = np.array([m.resistance_ohm for m in motors])
        self.k_emf = np.array([m.back_emf_constant_Vs_per_rad * m.gear_ratio for m in motors])
        self.k_torque = np.array([m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A for m in motors])
        self.J_m = np.array([m.inertia_kg_m2 for m in motors])
        self.B_m = np.array([m.damping_Nms_per_rad for m in motors])

    def motor_motion(self, t, y, signal):
        """(motor angles [rad], motor rates [rad/s]) at time t and state y."""
        lay = self.layout()
        return y[lay.theta], y[lay.omega]

    def motor_rates(self, t, y, signal, Tp, dy):
        """Write the motors' own state derivatives into ``dy`` (None when the motions are given)."""
        lay = self.layout()
        i, om = y[lay.i], y[lay.omega]
        v = np.asarray(signal.value(t), float)
        dy[lay.i] = (v - self.R * i - self.k_emf * om) / self.L
        dy[lay.theta] = om
        dy[lay.omega] = (self.k_torque * i - self.B_m * om - Tp @ self.R_m) / self.J_m

    def compiled_rhs_factory(self, signal):
        """f(t, y) as :meth:`rhs_factory` gives it, through the compiled
        :func:`tsmdob.kernels.joints.joint_dynamic_rhs` (the same equations, about 30x faster
        a call); ``signal.value(t)`` gives the motor voltages."""
        from ..kernels.joints import joint_dynamic_rhs

        R_m, R_q = np.ascontiguousarray(self.R_m), np.ascontiguousarray(self.R_q)
        tendon = np.ascontiguousarray(np.vstack([self.k, self.T0, self.phi, self.mu_c, self.sigma,
                                                 self.tension_only.astype(float)]))
        joint = np.ascontiguousarray(np.vstack([self.J, self.B, self.env_stiffness_Nm_per_rad,
                                                self.env_damping_Nms_per_rad]))
        motor = np.ascontiguousarray(np.vstack([self.L, self.R, self.k_emf, self.k_torque, self.J_m, self.B_m]))

        def rhs(t, y):
            return joint_dynamic_rhs(y, np.asarray(signal.value(t), float), R_m, R_q, tendon, joint, motor)

        return rhs


#: joint-chain plant models by name (the ``coupling`` of a joint chain)
JOINT_MODELS: dict[str, type[JointChainModel]] = {}


def register_joint_model(cls):
    """Make a joint-chain model class findable by its ``name`` (usable as a decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, JointChainModel)):
        raise ValueError(f"a joint-chain model must subclass JointChainModel, got {cls!r}")
    JOINT_MODELS[cls.name] = cls
    return cls


register_joint_model(JointAnglePlant)
register_joint_model(JointDynamicPlant)


def joint_model(params: JointChainParams, coupling: str = "joint_angle") -> JointChainModel:
    """The joint-chain model ``coupling`` for ``params``."""
    if isinstance(coupling, JointChainModel):
        return coupling
    if coupling not in JOINT_MODELS:
        raise ValueError(f"coupling of a joint chain must be one of {', '.join(JOINT_MODELS)}, got {coupling!r}")
    return JOINT_MODELS[coupling](params)
