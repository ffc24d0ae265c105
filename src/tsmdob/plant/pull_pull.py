"""The pull-pull drive (``[drive] kind = "pull_pull"``): tendons a and b antagonistic on
one motor pulley and one joint pulley, each pretensioned, both tied to the joint as fixed
anchors (:mod:`tsmdob.kernels.pull_pull`). Two couplings, as for one tendon:

* ``pull_pull_stall``, the stall reading: a massless motor pulley in torque balance,
  eta n_g K_t i_a = rho_l (T_in,a - T_in,b) (no inertia or bearing damping);
* ``pull_pull_dynamic``: the pulley with J_tot and B_tot of eq. (2).

F_ext = (rho_r / h)(T_out,a - T_out,b). ``plant_model(params, "stall")`` picks
``pull_pull_stall`` for pull-pull parameters (and ``"dynamic"`` the other)."""

from __future__ import annotations

from typing import ClassVar, final

import numpy as np

from ..kernels.pull_pull import PullPullPair
from ..kernels.registry import kernel_type as make_kernel_type
from .model import COMMON_CHANNELS, ODEReference, SegmentPlant, StallSegmentPlant, register_plant_model

__all__ = ["PullPullStallPlant", "PullPullDynamicPlant"]


class PullPullPlant(SegmentPlant):
    """Two tendons on one pulley, abstract; tendon a's parameters in :attr:`params`,
    tendon b's in :attr:`params_b` (``params.tendon_b_params``). The kernels run both
    tendons as the stall variant; the pulley is the pull-pull family's own."""

    coupling: ClassVar[str] = "stall"
    channels = {**COMMON_CHANNELS, "tension_in_b": "N", "theta": "rad", "omega": "rad/s"}

    def __init__(self, params):
        super().__init__(params)
        if not self.params.pull_pull:
            raise ValueError(f"the {self.name} plant needs drive.kind = 'pull_pull'")
        self.params_b = self.params.tendon_b_params
        self.tendon_a = StallSegmentPlant(self.params.replace(drive=None, tendon_b=None, route_b=None,
                                                              friction_b=None))
        self.tendon_b = StallSegmentPlant(self.params_b)

    @property
    def f_a(self) -> int:
        """Number of segments of tendon a (they come first in the state)."""
        return self.params.tendon.segments

    @property
    def f(self) -> int:
        """Total number of segments, tendon a's then tendon b's."""
        return self.f_a + self.params_b.tendon.segments

    @property
    def phi(self) -> np.ndarray:
        """The segments' wrap angles phi_i, rad: tendon a's then tendon b's."""
        return np.ascontiguousarray(np.concatenate([self.tendon_a.phi, self.tendon_b.phi]), dtype=float)

    @property
    def kernel_type(self) -> type:
        """The numba jitclass of both tendons (the stall variant; the pulley is handled by the pull-pull kernel)."""
        p = self.params
        return make_kernel_type("stall", p.friction.model, "tension_only" if p.tendon.slack else "linear", "anchor")

    def param_values(self) -> dict:
        """Tendon a's parameter values by name, with the pulley's torque and back-EMF constants per rad/s."""
        vals = super().param_values()
        m, ln = self.params.motor, self.params.link
        # the pulley's torque and back-EMF per rad/s, as the dynamic coupling's
        vals["k_emf"] = m.back_emf_constant_Vs_per_rad * m.gear_ratio
        vals["k_torque"] = m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A
        vals["rho_l"] = ln.motor_pulley_radius_m
        if not self.shaft_inertia:  # the stall reading: a massless pulley in torque balance
            vals["J"], vals["B"] = 0.0, 0.0
        return vals

    def kernel_plant(self):
        """The :class:`~tsmdob.kernels.pull_pull.PullPullPair` (plant a, plant b, f_a): both
        tendons' kernel types for the pull-pull family of the engine loop."""
        cls = self.kernel_type
        a = cls(*(float(x) for x in self.par_vector))
        b_vals = dict(zip(self.param_names(), self.par_vector, strict=True))
        b_vals.update({k: v for k, v in self.tendon_b.param_values().items()
                       if k in ("m", "b", "k", "sigma", "mu_c", "T0", "mu_s", "v_s", "sigma_1", "sigma_2", "v_reg")})
        b = cls(*(float(b_vals[n]) for n in self.param_names()))
        return PullPullPair(a, b, self.f_a)

    def holding_current(self) -> float:
        """i_0 = rho_l (T_0,a - T_0,b) / (eta n_g K_t): equal pretensions need none."""
        dT = self.params.tendon.pretension_N - self.params_b.tendon.pretension_N
        return dT / self.params.torque_to_tension_N_per_A

    def _split(self, q):
        q = np.asarray(q, float)
        return q[..., :self.f_a], q[..., self.f_a:]

    def tensions_in_np(self, qa1, qb1, theta):
        """(T_in,a, T_in,b) from the first segments' positions and the pulley angle."""
        ga = self.tendon_a.par_vector
        gb = self.tendon_b.par_vector
        names = self.param_names()
        k_a, T0a = ga[names.index("k")], ga[names.index("T0")]
        k_b, T0b = gb[names.index("k")], gb[names.index("T0")]
        rho = self.params.link.motor_pulley_radius_m
        Ta = T0a + k_a * (np.asarray(qa1) + rho * np.asarray(theta))
        Tb = T0b + k_b * (np.asarray(qb1) - rho * np.asarray(theta))
        if self.params.tendon.slack:
            Ta, Tb = np.maximum(Ta, 0.0), np.maximum(Tb, 0.0)
        return Ta, Tb

    def tension_in_states(self, q, i_a, theta):
        """(T_in,a, T_in,b), N, from the states ``q`` (shape (..., f)), i_a and theta_l."""
        q = np.asarray(q, float)
        return self.tensions_in_np(q[..., 0], q[..., self.f_a], theta)

    def proximal_displacement_np(self, q1, theta):
        """Tendon a's displacement at the pulley (its rim), positive toward the motor, m."""
        return self.params.link.motor_pulley_radius_m * np.asarray(theta, float)

    def forces_np(self, q, v, z, T_in, theta_r=0.0, omega_r=0.0):
        """(G, T, F) of both chains (a's segments, then b's); ``T_in`` = (T_in,a, T_in,b)."""
        qa, qb = self._split(q)
        va, vb = self._split(v)
        za, zb = self._split(z)
        Ga, Ta, Fa = self.tendon_a.forces_np(qa, va, za, T_in[0])
        Gb, Tb, Fb = self.tendon_b.forces_np(qb, vb, zb, T_in[1])
        return (np.concatenate([Ga, Gb], axis=-1), np.concatenate([Ta, Tb], axis=-1),
                np.concatenate([Fa, Fb], axis=-1))

    def distal_force_np(self, q, theta_r=0.0, omega_r=0.0):
        """F_ext = (rho_r / h)(T_out,a - T_out,b), N."""
        qa, qb = self._split(q)
        return self.tendon_a.distal_force_np(qa) - self.tendon_b.distal_force_np(qb)

@register_plant_model
@final
class PullPullStallPlant(PullPullPlant):
    """Pull-pull, the stall reading: a massless pulley in torque balance (an algebraic
    balance: no ODE right-hand side; check its engine against pull_pull_dynamic with a
    small J)."""

    name = "pull_pull_stall"
    shaft_inertia = False


@register_plant_model
@final
class PullPullDynamicPlant(PullPullPlant, ODEReference):
    """Pull-pull with the pulley's J_tot and B_tot of eq. (2)."""

    name = "pull_pull_dynamic"
    shaft_inertia = True

    def rhs_factory(self, ctrl_A, ctrl_B, ctrl_C, ctrl_D, reference):
        """f(t, y) for solve_ivp (the stall reading's massless pulley makes the torque
        balance algebraic, so only this coupling has one)."""
        g = self.param_dict
        lay = self.layout(ctrl_A.shape[0])
        fa = self.f_a
        ma = self.tendon_a.par_vector[self.param_names().index("m")]
        mb = self.tendon_b.par_vector[self.param_names().index("m")]
        u_hold = self.holding_voltage()
        ga = dict(zip(self.param_names(), self.tendon_a.par_vector, strict=True))
        gb = dict(zip(self.param_names(), self.tendon_b.par_vector, strict=True))

        def rhs(t, y):
            q, v, z = y[lay.q], y[lay.v], y[lay.z]
            i_a, th, om = y[lay.i], y[lay.theta], y[lay.omega]
            xc = y[lay.xc]
            Ta, Tb = self.tensions_in_np(q[0], q[fa], th)
            G, T, _ = self.forces_np(q, v, z, (Ta, Tb))
            dy = np.zeros_like(y)
            dy[lay.q] = v
            dy[lay.v][:fa] = G[:fa] / ma
            dy[lay.v][fa:] = G[fa:] / mb
            dz = np.empty_like(z)
            dz[:fa] = self.tendon_a.friction_rate_np(ga, z[:fa], v[:fa])
            dz[fa:] = self.tendon_b.friction_rate_np(gb, z[fa:], v[fa:])
            dy[lay.z] = dz
            F_ext = self.distal_force_np(q)
            w = np.array([reference(t), F_ext])
            u = ctrl_C[0] @ xc + ctrl_D[0] @ w + u_hold
            dy[lay.i] = (u - g["R"] * i_a - g["k_emf"] * om) / g["L"]
            dy[lay.theta] = om
            dy[lay.omega] = (g["k_torque"] * i_a - g["rho_l"] * (Ta - Tb) - g["B"] * om) / g["J"]
            dy[lay.xc] = ctrl_A @ xc + ctrl_B @ w
            return dy

        return rhs, lay

    def jac_sparsity(self, nc: int) -> np.ndarray:
        """A full (dense) Jacobian pattern: the pulley couples both chains."""
        size = self.layout(nc).size
        return np.ones((size, size), dtype=bool)

