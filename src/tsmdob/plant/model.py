"""Segment plant, eqs. (21)-(24), driven by the DC motor, eqs. (1)-(2).

Positions are displacements from rest, ``x_i = (i-1) l/f + q_i``; the distal anchor
is fixed (q_{f+1} = 0). Tensions T_i = k (q_{i+1} - q_i), T_out = T_f = -k q_f
(the paper's T_i = k (x_{i+1} - x_i - l/f)). Normal force N_i = phi_i (T_{i-1} + T_i)/2
with T_0 := T_in, friction F_{d,i} = z_i N_i with the Dahl state z_i (the paper's
mu_{d,i}), z_i' = sigma (v_i - z_i |v_i| / mu_c). phi_i is segment i's own wrap angle
on the route (l/(r f) for the paper's single arc).

Motor couplings (EQUATIONS.md, open choice):

* ``stall`` (default, the paper's assumption): T_in = eta n_g K_t i_a / rho_l; the
  back-EMF uses dtheta_l/dt = -v_1/rho_l (the tendon winds onto the pulley).
* ``dynamic``: the shaft J_tot theta'' + B_tot theta' = eta n_g K_t i_a - rho_l T_in,
  eq. (2)/(4), pulls segment 1 through one more tendon spring,
  T_in = k (q_1 + rho_l theta_l).

Electrical dynamics (1) in both: L_a i' + R_a i = v_m - K_e n_g theta_l'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.trapezoid import NPAR, PAR
from ..params.groups import TSMParams

COUPLINGS = ("stall", "dynamic")


@dataclass(frozen=True)
class StateLayout:
    """Layout of the reference state vector y = [q, v, z, i_a, theta_l, omega_l, xc]."""

    f: int
    nc: int

    @property
    def q(self):
        return slice(0, self.f)

    @property
    def v(self):
        return slice(self.f, 2 * self.f)

    @property
    def z(self):
        return slice(2 * self.f, 3 * self.f)

    @property
    def i(self):
        return 3 * self.f

    @property
    def theta(self):
        return 3 * self.f + 1

    @property
    def omega(self):
        return 3 * self.f + 2

    @property
    def xc(self):
        return slice(3 * self.f + 3, 3 * self.f + 3 + self.nc)

    @property
    def size(self):
        return 3 * self.f + 3 + self.nc


@dataclass(frozen=True)
class PlantModel:
    """The plant's numbers as the kernels need them, for one parameter set."""

    params: TSMParams
    coupling: str = "stall"

    def __post_init__(self):
        if self.coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {', '.join(COUPLINGS)}, "
                             f"got {self.coupling!r}")

    @property
    def f(self) -> int:
        return self.params.tendon.segments

    @property
    def phi(self) -> np.ndarray:
        return self.params.segment_wrap_rad

    def pars(self, step_s: float, *, force_tol_N: float = 1e-9, max_iter: int = 200,
             tension_limit_N: float = 1e6) -> np.ndarray:
        p = self.params
        m, t, fr, ln = p.motor, p.tendon, p.friction, p.link
        dyn = self.coupling == "dynamic"
        out = np.zeros(NPAR)
        vals = {
            "m": t.segment_mass_kg, "b": t.damping_Ns_per_m, "k": t.segment_stiffness_N_per_m,
            "sigma": fr.dahl_stiffness_per_m, "mu_c": fr.coulomb_coefficient,
            "L": m.inductance_H, "R": m.resistance_ohm,
            # back-EMF K_e n_g theta': per rad/s (dynamic) or per m/s of v_1 (stall)
            "k_emf": m.back_emf_constant_Vs_per_rad * m.gear_ratio / (
                1.0 if dyn else ln.motor_pulley_radius_m),
            # eta n_g K_t i: torque (dynamic) or T_in = that / rho_l (stall)
            "k_torque": m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A / (
                1.0 if dyn else ln.motor_pulley_radius_m),
            "rho_l": ln.motor_pulley_radius_m, "J": m.inertia_kg_m2, "B": m.damping_Nms_per_rad,
            "c_y": ln.force_per_tension, "coupling": 1.0 if dyn else 0.0, "h": step_s,
            "force_tol": force_tol_N, "max_iter": float(max_iter),
            "tension_limit": tension_limit_N,
        }
        for name, val in vals.items():
            out[PAR[name]] = val
        return out

    # ---- numpy reference --------------------------------------------------------
    def rhs_factory(self, ctrl_A, ctrl_B, ctrl_C, ctrl_D, reference):
        """f(t, y) for solve_ivp: the continuous plant with a continuous controller
        x_c' = A x_c + B [r, y], u = C[0] x_c + D[0] [r, y]."""
        pr = self.pars(1.0)
        g = {name: pr[j] for name, j in PAR.items()}
        f, phi = self.f, self.phi
        lay = StateLayout(f, ctrl_A.shape[0])
        dyn = self.coupling == "dynamic"
        k, b, m = g["k"], g["b"], g["m"]

        def rhs(t, y):
            q, v, z = y[lay.q], y[lay.v], y[lay.z]
            i_a, th, om = y[lay.i], y[lay.theta], y[lay.omega]
            xc = y[lay.xc]
            T_in = k * (q[0] + g["rho_l"] * th) if dyn else g["k_torque"] * i_a
            T = np.empty(f)
            T[:-1] = k * (q[1:] - q[:-1])
            T[-1] = -k * q[-1]
            left = np.concatenate(([T_in], T[:-1]))
            F = z * 0.5 * phi * (left + T)
            vl = np.concatenate(([v[0]], v[:-1]))
            vr = np.concatenate((v[1:], [0.0]))
            G = b * (vr - 2 * v + vl) + T - left - F
            dy = np.zeros_like(y)
            dy[lay.q] = v
            dy[lay.v] = G / m
            if g["mu_c"] > 0:
                dy[lay.z] = g["sigma"] * (v - z * np.abs(v) / g["mu_c"])
            w = np.array([reference(t), -g["c_y"] * k * q[-1]])
            u = ctrl_C[0] @ xc + ctrl_D[0] @ w
            eb = g["k_emf"] * om if dyn else -g["k_emf"] * v[0]
            dy[lay.i] = (u - g["R"] * i_a - eb) / g["L"]
            if dyn:
                dy[lay.theta] = om
                dy[lay.omega] = (g["k_torque"] * i_a - g["rho_l"] * T_in - g["B"] * om) / g["J"]
            dy[lay.xc] = ctrl_A @ xc + ctrl_B @ w
            return dy

        return rhs, lay

    def jac_sparsity(self, nc: int) -> np.ndarray:
        """Structural non-zeros of d rhs / d y for the reference state layout."""
        f = self.f
        lay = StateLayout(f, nc)
        S = np.zeros((lay.size, lay.size), dtype=bool)
        idx = np.arange(f)
        S[idx, f + idx] = True  # q' = v
        for i in range(f):
            for j in (i - 1, i, i + 1):
                if 0 <= j < f:
                    S[f + i, j] = S[f + i, f + j] = True
            S[f + i, 2 * f + i] = True
            S[2 * f + i, f + i] = S[2 * f + i, 2 * f + i] = True
        S[f, lay.i] = S[f, lay.theta] = S[f + 1, lay.i] = S[f + 1, lay.theta] = True
        S[lay.i, :] = True  # u depends on xc and q_f, back-EMF on v_1 / omega
        S[lay.theta, lay.omega] = True
        S[lay.omega, [lay.i, lay.theta, lay.omega, 0]] = True
        S[lay.xc, :] = True
        return S
