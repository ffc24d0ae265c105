"""The plant-model contract and its first implementation, the segment plant of eqs.
(21)-(24) driven by the DC motor of eqs. (1)-(2).

The contract (:class:`PlantModel`): a plant model is a stateless description of one
parameter set that declares

* ``name`` (what TOML, the CLI and sweeps call it) and ``kernel_type`` (the kernels'
  named-tuple class of the variant, :mod:`tsmdob.kernels.drives`);
* its parameter vector with names (:meth:`param_names`, :meth:`pars`; kernels index it
  by the generated constants of :mod:`tsmdob.kernels.layout`);
* its state layout (:meth:`layout`) and the channels it records, with units
  (:attr:`channels`);
* :meth:`kernel_plant`, the named tuple the engine runs, and ``kernel`` /
  ``batch_kernel``, the engine entry points (default: the implicit trapezoidal engine;
  every entry point has the signature of :func:`tsmdob.kernels.run_trapezoid`);
* a numpy reference: :meth:`rhs_factory` for ``scipy.integrate.solve_ivp``,
  :meth:`jac_sparsity`, :meth:`tension_in`.

Models are found by name through :data:`PLANT_MODELS` (:func:`plant_model`,
:func:`register_plant_model`).

The segment plant: positions are displacements from rest, ``x_i = (i-1) l/f + q_i``;
the distal anchor is fixed (q_{f+1} = 0). Tensions T_i = k (q_{i+1} - q_i),
T_out = T_f = -k q_f (the paper's T_i = k (x_{i+1} - x_i - l/f)). Normal force
N_i = phi_i (T_{i-1} + T_i)/2 with T_0 := T_in, friction F_{d,i} = z_i N_i with the Dahl
state z_i (the paper's mu_{d,i}), z_i' = sigma (v_i - z_i abs(v_i) / mu_c). phi_i is
segment i's own wrap angle on the route (l/(r f) for the paper's single arc).

Motor couplings (EQUATIONS.md, open choice), the two variants:

* ``stall`` (default, the paper's assumption): T_in = eta n_g K_t i_a / rho_l; the
  back-EMF uses dtheta_l/dt = -v_1/rho_l (the tendon winds onto the pulley).
* ``dynamic``: the shaft J_tot theta'' + B_tot theta' = eta n_g K_t i_a - rho_l T_in,
  eq. (2)/(4), pulls segment 1 through one more tendon spring,
  T_in = k (q_1 + rho_l theta_l).

Electrical dynamics (1) in both: L_a i' + R_a i = v_m - K_e n_g theta_l'.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar, final

import numpy as np

from ..kernels.batch import run_batch
from ..kernels.layout import DRIVE_STATES, SEG, SEGMENT_BLOCKS_IN_STATE, SEGMENT_PARAMS
from ..kernels.loop import run_plant_engine, run_trapezoid
from ..kernels.registry import kernel_type as make_kernel_type
from ..params.friction_laws import friction_law
from ..params.groups import TSMParams

__all__ = ["PlantModel", "SegmentPlant", "SingleTendonPlant", "ODEReference", "SingleTendonODE", "StallDrive",
           "DynamicDrive", "StallSegmentPlant", "DynamicSegmentPlant", "StateLayout",
           "PLANT_MODELS", "plant_model", "register_plant_model", "segment_forces_np", "friction_coefficient_np",
           "friction_rate_np"]

#: Channels every plant records (name: unit).
COMMON_CHANNELS = {"time": "s", "reference": "N", "force": "N", "voltage": "V", "d_hat": "V", "current": "A",
                   "tension_in": "N", "proximal_displacement": "m", "distal_displacement": "m", "tension": "N",
                   "friction": "N", "dahl": "-", "position": "m", "velocity": "m/s"}


@dataclass(frozen=True)
class StateLayout:
    """Layout of the state vector y = [q, v, z, i_a, theta_l, omega_l, xc] (then
    theta_r, omega_r of a moving joint, ``joint``) that the engine, the explicit peer and
    the numpy reference share, read from its one definition in
    :mod:`tsmdob.kernels.layout` (``SEGMENT_STATES``, ``DRIVE_STATE_NAMES``)."""

    f: int
    nc: int
    joint: bool = False

    @property
    def _drive(self):
        return SEGMENT_BLOCKS_IN_STATE * self.f

    @property
    def q(self):
        """Slice of the segment displacements q_1..q_f (m)."""
        return slice(0, self.f)

    @property
    def v(self):
        """Slice of the segment velocities v_1..v_f (m/s)."""
        return slice(self.f, 2 * self.f)

    @property
    def z(self):
        """Slice of the friction states z_1..z_f (Dahl's mu_{d,i}, dimensionless)."""
        return slice(2 * self.f, SEGMENT_BLOCKS_IN_STATE * self.f)

    @property
    def i(self):
        """Index of the armature current i_a (A)."""
        return self._drive

    @property
    def theta(self):
        """Index of the motor pulley angle theta_l (rad)."""
        return self._drive + 1

    @property
    def omega(self):
        """Index of the motor pulley rate omega_l = dtheta_l/dt (rad/s)."""
        return self._drive + 2

    @property
    def xc(self):
        """Slice of the controller states."""
        return slice(self._drive + DRIVE_STATES, self._drive + DRIVE_STATES + self.nc)

    @property
    def theta_r(self):
        """Index of the joint angle theta_r (rad) of a moving joint, eq. (3)."""
        return self._drive + DRIVE_STATES + self.nc

    @property
    def omega_r(self):
        """Index of the joint rate omega_r (rad/s) of a moving joint, eq. (3)."""
        return self._drive + DRIVE_STATES + self.nc + 1

    @property
    def size(self):
        """Length of the state vector."""
        return self._drive + DRIVE_STATES + self.nc + (2 if self.joint else 0)


def segment_forces_np(q, v, z, T_in, phi, k, b, *, T0=0.0, tension_only=False, qd=0.0, vd=0.0):
    """numpy reference of :func:`tsmdob.kernels.chain.segment_forces`: (G, T, F) for q,
    v and the friction coefficients z (Dahl's state; for other laws
    :func:`friction_coefficient_np`) of shape (..., f) and T_in of shape (...), with
    pretension ``T0``, if ``tension_only`` springs that carry tension only, and the
    distal end at displacement ``qd`` and velocity ``vd`` (0 at the fixed anchor)."""
    q, v, z = np.asarray(q, float), np.asarray(v, float), np.asarray(z, float)
    qd, vd = np.asarray(qd, float), np.asarray(vd, float)
    T = np.empty_like(q)
    T[..., :-1] = T0 + k * (q[..., 1:] - q[..., :-1])
    T[..., -1] = T0 + k * (qd - q[..., -1])
    if tension_only:
        T = np.maximum(T, 0.0)
    # the neighbours' tensions and velocities by slices (no concatenation: solve_ivp calls
    # this once per right-hand side)
    left = np.empty_like(T)
    left[..., 0] = T_in
    left[..., 1:] = T[..., :-1]
    F = z * 0.5 * phi * (left + T)
    vl = np.empty_like(v)
    vl[..., 0] = v[..., 0]
    vl[..., 1:] = v[..., :-1]
    vr = np.empty_like(v)
    vr[..., :-1] = v[..., 1:]
    vr[..., -1] = vd
    G = b * (vr - 2 * v + vl) + T - left - F
    return G, T, F


def friction_coefficient_np(law: str, g: dict, z, v):
    """numpy reference of the kernels' ``friction_coefficient`` (law by name, parameters
    ``g`` by the names of SEGMENT_PARAMS; the law's ``coefficient_np``,
    :mod:`tsmdob.params.friction_laws`). An unknown law raises, naming the known ones."""
    return friction_law(law).coefficient_np(g, z, v)


def friction_rate_np(law: str, g: dict, z, v):
    """numpy reference of the kernels' ``friction_rate``: dz/dt of the law's state (its
    ``rate_np``). An unknown law raises, naming the known ones."""
    return friction_law(law).rate_np(g, z, v)


class PlantModel(ABC):
    """A plant model for one parameter set (see the module docstring for the contract)."""

    name: ClassVar[str]
    kernel_type: ClassVar[type]
    #: channels this model records, name: unit
    channels: ClassVar[dict]
    #: for a reduced model, the name of the full model it stands for (``simulate(...,
    #: check_full=True)`` runs both)
    full_model: ClassVar = None
    #: for a reduced model, the engine path that runs it in place of ``full_model``
    #: (:data:`tsmdob.sim.paths.ENGINES`: ``"reduced"``, ``"reduced_dahl"``)
    reduced_path: ClassVar = None
    #: whether it has the linear chain models (``linear_frictionless``, ``linear_sticking``,
    #: ``mass_damping_stiffness``: one tendon, :class:`SingleTendonPlant`)
    linear_chain: ClassVar[bool] = False
    #: the engine entry point (``kernels.loop.run_trapezoid``, the engine loop at one step
    #: size) and the batch form every model shares (``kernels.batch.run_batch``)
    kernel: ClassVar = staticmethod(run_trapezoid)
    batch_kernel: ClassVar = staticmethod(run_batch)
    #: the adaptive-step entry point (``kernels.loop.run_plant_engine``: the family's engine) and its batch form
    adaptive_kernel: ClassVar = staticmethod(run_plant_engine)
    adaptive_batch_kernel: ClassVar = staticmethod(run_batch)

    def __init__(self, params: TSMParams):
        if not isinstance(params, TSMParams):
            raise ValueError(f"params must be a TSMParams, got {type(params).__name__}")
        self.params = params

    def __repr__(self):
        return f"{type(self).__name__}({self.params.name!r})"

    @property
    def ode_reference(self) -> bool:
        """Whether it has a numpy reference right-hand side for ``simulate_ivp``
        (:class:`ODEReference`: ``rhs_factory``, ``jac_sparsity``)."""
        return isinstance(self, ODEReference)

    @property
    def f(self) -> int:
        """f, the number of tendon segments (Table 2: 20)."""
        return self.params.tendon.segments

    @cached_property
    def phi(self) -> np.ndarray:
        """The segments' wrap angles phi_i [rad], C-contiguous (computed once per model;
        the parameters are frozen)."""
        return np.ascontiguousarray(self.params.segment_wrap_rad, dtype=float)

    def layout(self, nc: int) -> StateLayout:
        """The :class:`StateLayout` of this model with ``nc`` controller states."""
        return StateLayout(self.f, nc, self.params.environment is not None)

    @staticmethod
    def param_names() -> tuple:
        """Names of the kernel parameter vector's entries, in order."""
        return SEGMENT_PARAMS

    @abstractmethod
    def param_values(self) -> dict:
        """The parameter vector's values by name (SI units)."""

    @cached_property
    def par_vector(self) -> np.ndarray:
        """The parameter vector, read-only, in the order of :meth:`param_names`."""
        vals = self.param_values()
        names = self.param_names()
        if set(vals) != set(names):
            raise ValueError(f"{type(self).__name__}.param_values must give {names}, got {sorted(vals)}")
        out = np.array([vals[n] for n in names], float)
        out.flags.writeable = False
        return out

    @cached_property
    def param_dict(self) -> dict:
        """The parameter vector's values by name (a dict over :attr:`par_vector`, made once;
        read it, don't change it)."""
        return dict(zip(self.param_names(), self.par_vector, strict=True))

    def pars(self) -> np.ndarray:
        """A copy of the parameter vector."""
        return self.par_vector.copy()

    def kernel_plant(self):
        """The named tuple of parameters the engine runs (this variant's class); the wrap
        angles go beside it as :attr:`phi`."""
        return self.kernel_type(*(float(x) for x in self.par_vector))

    @abstractmethod
    def tension_in_states(self, q, i_a, theta):
        """T_in at states q (shape (..., f)), the current and the shaft angle (numpy; a
        pull-pull drive gives the pair (T_in,a, T_in,b))."""

    def holding_current(self) -> float:
        """i_0, the current whose torque holds the pretension T_0 at rest, A:
        rho_l T_0 / (eta n_g K_t)."""
        return self.params.tendon.pretension_N / self.params.torque_to_tension_N_per_A

    def holding_voltage(self) -> float:
        """The voltage the drive adds at the plant input to hold T_0 at rest
        (``tendon.pretension_hold = "motor_bias"``: R_a i_0; otherwise 0), V."""
        if self.params.tendon.pretension_hold != "motor_bias":
            return 0.0
        return self.params.motor.resistance_ohm * self.holding_current()

    def rest_state(self, nc: int) -> np.ndarray:
        """The rest state in :meth:`layout`: the tendon at its pretension T_0 (the
        positions are measured from there), the motor at its holding current, the
        rest zero."""
        y = np.zeros(self.layout(nc).size)
        y[self.layout(nc).i] = self.holding_current()
        return y



class ODEReference(ABC):
    """A plant model with a numpy reference right-hand side for ``solve_ivp``
    (:func:`tsmdob.sim.ivp.simulate_ivp`); models without one (a quasi-static reduced
    plant, a massless pulley's algebraic torque balance) do not derive from it and say so
    by :attr:`PlantModel.ode_reference`."""

    @abstractmethod
    def rhs_factory(self, ctrl_A, ctrl_B, ctrl_C, ctrl_D, reference):
        """(f(t, y), layout) for solve_ivp under a continuous controller."""

    @abstractmethod
    def jac_sparsity(self, nc: int) -> np.ndarray:
        """Structural non-zeros of d rhs / d y."""


class SegmentPlant(PlantModel):
    """The segment chain (21)-(24) with the motor (1)-(2), abstract: what every plant made
    of segment chains shares (its kernel type, parameters, forces and friction). Its kernel
    type follows the parameters: the drive's kernel variant (``coupling``),
    ``friction.model`` and ``tendon.slack`` (:func:`tsmdob.kernels.kernel_type`)."""

    #: the kernels' drive variant of this plant ("stall" or "dynamic",
    #: :data:`tsmdob.kernels.DRIVES`)
    coupling: ClassVar[str]
    @property
    @abstractmethod
    def shaft_inertia(self) -> bool:
        """Whether the motor shaft is a state with its inertia (the dynamic coupling's
        eq. (2)) rather than the stall reading's torque balance (a class attribute of each
        concrete model or its drive mixin)."""

    @property
    def kernel_type(self) -> type:
        """The numba jitclass of this coupling, friction law, spring law and distal end
        (:mod:`tsmdob.kernels.registry`)."""
        p = self.params
        return make_kernel_type(self.coupling, p.friction.model, "tension_only" if p.tendon.slack else "linear",
                                "anchor" if p.environment is None else "joint")

    @property
    def friction_law(self) -> str:
        """The friction law's name (``params.friction.model``, e.g. ``"dahl"``)."""
        return self.params.friction.model

    def forces_np(self, q, v, z, T_in, theta_r=0.0, omega_r=0.0):
        """(G, T, F) of the chain at states q, v, z (shape (..., f)), T_in and the joint's
        state: the numpy reference with this model's friction and spring laws."""
        g = self.param_dict
        c = friction_coefficient_np(self.friction_law, g, z, v)
        qd, vd = -g["rho_r"] * np.asarray(theta_r, float), -g["rho_r"] * np.asarray(omega_r, float)
        return segment_forces_np(q, v, c, T_in, self.phi, g["k"], g["b"], T0=g["T0"],
                                 tension_only=self.params.tendon.slack, qd=qd, vd=vd)

    def param_values(self) -> dict:
        """The kernel parameter vector's values by name (SI units; ``k_emf`` per rad/s or per m/s of v_1)."""
        p = self.params
        m, t, fr, ln = p.motor, p.tendon, p.friction, p.link
        per = 1.0 if self.shaft_inertia else ln.motor_pulley_radius_m
        return {
            "m": t.segment_mass_kg, "b": t.segment_damping_Ns_per_m, "k": t.segment_stiffness_N_per_m,
            "sigma": fr.dahl_stiffness_per_m, "mu_c": fr.coulomb_coefficient,
            "L": m.inductance_H, "R": m.resistance_ohm,
            # back-EMF K_e n_g theta': per rad/s (dynamic) or per m/s of v_1 (stall)
            "k_emf": m.back_emf_constant_Vs_per_rad * m.gear_ratio / per,
            # eta n_g K_t i: torque (dynamic) or T_in = that / rho_l (stall)
            "k_torque": m.efficiency * m.gear_ratio * m.torque_constant_Nm_per_A / per,
            "rho_l": ln.motor_pulley_radius_m, "J": m.inertia_kg_m2, "B": m.damping_Nms_per_rad,
            "c_y": ln.force_per_tension,
            "T0": t.pretension_N, "mu_s": fr.mu_s, "v_s": fr.stribeck_velocity_m_per_s,
            "sigma_1": fr.microdamping_s_per_m, "sigma_2": fr.viscous_coefficient_s_per_m,
            "v_reg": fr.regularization_velocity_m_per_s,
            "rho_r": ln.joint_pulley_radius_m, "h_c": ln.contact_length_m, "J_r": ln.joint_inertia_kg_m2,
            "B_r": ln.joint_damping_Nms_per_rad,
            "K_env": 0.0 if p.environment is None else p.environment.stiffness_N_per_m,
            "D_env": 0.0 if p.environment is None else p.environment.damping_Ns_per_m,
        }

    def distal_force_np(self, q, theta_r=0.0, omega_r=0.0):
        """F_ext from the positions q (shape (..., f)) and the joint's state, N: c_y T_out at
        the fixed anchor, the environment's force with a moving joint."""
        g = self.param_dict
        if self.params.environment is not None:
            h = g["h_c"]
            return g["c_y"] * g["T0"] + g["K_env"] * h * np.asarray(theta_r) + g["D_env"] * h * np.asarray(omega_r)
        T_out = g["T0"] - g["k"] * np.asarray(q, float)[..., -1]
        return g["c_y"] * (np.maximum(T_out, 0.0) if self.params.tendon.slack else T_out)

    def force_from_state(self, state, nc: int) -> float:
        """F_ext at a state vector of :meth:`layout` (nc controller states), N."""
        lay = self.layout(nc)
        th, om = (state[lay.theta_r], state[lay.omega_r]) if lay.joint else (0.0, 0.0)
        return float(self.distal_force_np(state[lay.q], th, om))

    def friction_rate_np(self, g, z, v):
        """dz/dt of the friction law (numpy reference of the kernel's ``friction_rate``);
        Dahl: z' = sigma (v - z abs(v) / mu_c)."""
        return friction_rate_np(self.friction_law, g, z, v)



class SingleTendonPlant(SegmentPlant):
    """One tendon between the motor and the distal end, abstract: T_in from its drive
    (:meth:`tension_in`, by a drive mixin such as :class:`StallDrive`) and the linear chain
    models; :class:`SingleTendonODE` adds the numpy reference right-hand side."""

    linear_chain: ClassVar[bool] = True

    @abstractmethod
    def tension_in(self, q1, i_a, theta):
        """T_in from q_1, the current and the shaft angle (numpy, any shape)."""

    def tension_in_states(self, q, i_a, theta):
        """T_in at states q (shape (..., f)): :meth:`tension_in` of q_1."""
        return self.tension_in(np.asarray(q)[..., 0], i_a, theta)

    def mass_damping_stiffness(self):
        """(M, D, K) of the chain, M q'' + D q' + K q = -T_in e_1 (SI units): segment mass,
        the dampers b between neighbours (first segment: b (v_2 - v_1); the anchor's
        v_{f+1} = 0), the springs k between neighbours and to the anchor."""
        g = self.param_dict
        f = self.f
        ring = 2.0 * np.eye(f) - np.eye(f, k=1) - np.eye(f, k=-1)
        ring[0, 0] = 1.0  # the first segment has no spring or damper on its motor side
        return g["m"] * np.eye(f), g["b"] * ring, g["k"] * ring

    def linear_sticking(self, tension_N: float):
        """The segment plant linearised while every segment sticks, at a uniform
        operating tension ``tension_N``: Dahl's pre-sliding makes each segment's friction
        a spring of stiffness sigma N_i = sigma phi_i T to the sheath (dz/dq = sigma at
        z = 0), so M q'' + D q' + (K + diag(sigma phi_i T)) q = -T_in e_1. Same form and
        states as :meth:`linear_frictionless`."""
        import control

        P = self.linear_frictionless()
        g = self.param_dict
        f = self.f
        A = np.array(P.A)
        A[f:2 * f, :f] -= np.diag(g["sigma"] * self.phi * float(tension_N)) / g["m"]
        return control.ss(A, P.B, P.C, P.D, inputs=["v_m"], outputs=["F_ext"],
                          name=f"segment plant [{self.name}, sticking at {1e3 * float(tension_N):.0f} mN]")

    def linear_frictionless(self):
        """The segment plant without friction (mu_c = 0, so z drops out) as a
        ``control.StateSpace`` from the motor voltage v_m [V] to F_ext [N], for the
        model's coupling. States: q (f), v (f), i_a, and for the dynamic coupling
        theta_l, omega_l. The chain's modes, and with the dynamic coupling the
        motor-tendon mode, are its poles."""
        import control

        g = self.param_dict
        f = self.f
        M, D, K = self.mass_damping_stiffness()
        dyn = self.shaft_inertia
        n = 2 * f + (3 if dyn else 1)
        ii = 2 * f  # current
        A = np.zeros((n, n))
        A[:f, f:2 * f] = np.eye(f)
        A[f:2 * f, :f] = -K / g["m"]
        A[f:2 * f, f:2 * f] = -D / g["m"]
        # T_in as a row over the states, and the back-EMF row
        t_in = np.zeros(n)
        emf = np.zeros(n)
        if dyn:
            th, om = 2 * f + 1, 2 * f + 2
            t_in[0], t_in[th] = g["k"], g["k"] * g["rho_l"]
            emf[om] = g["k_emf"]
            A[th, om] = 1.0
            A[om, :] = -g["rho_l"] * t_in / g["J"]
            A[om, ii] += g["k_torque"] / g["J"]
            A[om, om] -= g["B"] / g["J"]
        else:
            t_in[ii] = g["k_torque"]
            emf[f] = -g["k_emf"]
        A[f, :] -= t_in / g["m"]  # the first segment is pulled by T_in
        A[ii, :] -= emf / g["L"]
        A[ii, ii] -= g["R"] / g["L"]
        B = np.zeros((n, 1))
        B[ii, 0] = 1.0 / g["L"]
        C = np.zeros((1, n))
        C[0, f - 1] = -g["c_y"] * g["k"]
        return control.ss(A, B, C, np.zeros((1, 1)), inputs=["v_m"], outputs=["F_ext"],
                          name=f"segment plant [{self.name}, frictionless]")

class SingleTendonODE(ODEReference):
    """The numpy reference right-hand side of one segment chain with its drive (a mixin
    for a :class:`SingleTendonPlant` with a drive mixin): ``rhs_factory`` and
    ``jac_sparsity`` for ``solve_ivp``."""

    @abstractmethod
    def _shaft_rates(self, g, i_a, om, T_in):
        """(theta', omega') of the numpy reference."""

    @abstractmethod
    def _back_emf(self, g, v1, om):
        """e_b of the numpy reference."""

    def rhs_factory(self, ctrl_A, ctrl_B, ctrl_C, ctrl_D, reference):
        """f(t, y) for solve_ivp: the continuous plant with a continuous controller
        ``x_c' = A x_c + B [r, y]``, ``u = C[0] x_c + D[0] [r, y]``."""
        pr = self.par_vector
        g = {name: pr[SEG[name]] for name in self.param_names()}
        lay = self.layout(ctrl_A.shape[0])
        m = g["m"]
        u_hold = self.holding_voltage()

        # the layout's indices, read once (its properties build them on every access)
        sq, sv, sz, ii, ith, iom, sxc = lay.q, lay.v, lay.z, lay.i, lay.theta, lay.omega, lay.xc
        joint = lay.joint
        ithr, iomr = (lay.theta_r, lay.omega_r) if joint else (None, None)

        def rhs(t, y):
            q, v, z = y[sq], y[sv], y[sz]
            i_a, th, om = y[ii], y[ith], y[iom]
            xc = y[sxc]
            thr, omr = (y[ithr], y[iomr]) if joint else (0.0, 0.0)
            T_in = self.tension_in(q[0], i_a, th)
            G, T, _ = self.forces_np(q, v, z, T_in, thr, omr)
            dy = np.zeros_like(y)
            dy[sq] = v
            dy[sv] = G / m
            dy[sz] = self.friction_rate_np(g, z, v)
            F_ext = self.distal_force_np(q, thr, omr)
            if joint:  # the joint (3)
                dy[ithr] = omr
                dy[iomr] = (g["rho_r"] * T[-1] - g["h_c"] * F_ext - g["B_r"] * omr) / g["J_r"]
            w = np.array([reference(t), F_ext])
            u = ctrl_C[0] @ xc + ctrl_D[0] @ w + u_hold
            dy[ii] = (u - g["R"] * i_a - self._back_emf(g, v[0], om)) / g["L"]
            dy[ith], dy[iom] = self._shaft_rates(g, i_a, om, T_in)
            dy[sxc] = ctrl_A @ xc + ctrl_B @ w
            return dy

        return rhs, lay

    def jac_sparsity(self, nc: int) -> np.ndarray:
        """Boolean sparsity pattern of the right-hand side's Jacobian with ``nc`` controller states,
        for ``solve_ivp``."""
        f = self.f
        lay = self.layout(nc)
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
        # u = C x_c + D [r, F_ext] with F_ext from q_f at the fixed anchor; the back-EMF reads
        # v_1 (stall) or omega (dynamic): the current's and the controller's rows read only
        # these columns (a dense row would keep solve_ivp from grouping any two columns of
        # its finite-difference Jacobian: one right-hand side per state for each Jacobian)
        reads = np.r_[f - 1, f, lay.i, lay.theta, lay.omega, np.arange(lay.size)[lay.xc]]
        S[lay.i, reads] = True
        S[lay.theta, lay.omega] = True
        S[lay.omega, [lay.i, lay.theta, lay.omega, 0]] = True
        S[lay.xc, reads] = True
        if lay.joint:  # F_ext from the joint's state and the environment: kept dense
            S[lay.i, :] = S[lay.xc, :] = True
            S[lay.theta_r, lay.omega_r] = True
            S[lay.omega_r, :] = True
            S[:, lay.theta_r] = S[:, lay.omega_r] = True
        return S


class StallDrive:
    """The paper's stall coupling, as a drive mixin: T_in = eta n_g K_t i_a / rho_l, the
    back-EMF from theta_l' = -v_1/rho_l, no shaft state."""

    coupling: ClassVar[str] = "stall"
    shaft_inertia: ClassVar[bool] = False

    def tension_in(self, q1, i_a, theta):
        """T_in = eta n_g K_t i_a / rho_l, N: the stall reading's torque balance (zero floor for a slack tendon)."""
        T = self.par_vector[SEG.k_torque] * np.asarray(i_a, float)
        return np.maximum(T, 0.0) if self.params.tendon.slack else T

    def proximal_displacement_np(self, q1, theta):
        """The tendon's displacement at the motor pulley, positive toward the motor, m."""
        return -np.asarray(q1, float)

    def _back_emf(self, g, v1, om):
        return -g["k_emf"] * v1

    def _shaft_rates(self, g, i_a, om, T_in):
        return 0.0, 0.0


class DynamicDrive:
    """The dynamic coupling, as a drive mixin: the shaft of eq. (2)/(4) pulls segment 1
    through one more tendon spring, T_in = T_0 + k (q_1 + rho_l theta_l)."""

    coupling: ClassVar[str] = "dynamic"
    shaft_inertia: ClassVar[bool] = True

    def tension_in(self, q1, i_a, theta):
        """T_in = T_0 + k (q_1 + rho_l theta_l), N: the dynamic reading's tendon spring to the pulley."""
        p = self.par_vector
        T = p[SEG.T0] + p[SEG.k] * (np.asarray(q1, float) + p[SEG.rho_l] * np.asarray(theta, float))
        return np.maximum(T, 0.0) if self.params.tendon.slack else T

    def proximal_displacement_np(self, q1, theta):
        """The tendon's displacement at the motor pulley (its rim), positive toward the motor, m."""
        return self.par_vector[SEG.rho_l] * np.asarray(theta, float)

    def _back_emf(self, g, v1, om):
        return g["k_emf"] * om

    def _shaft_rates(self, g, i_a, om, T_in):
        return om, (g["k_torque"] * i_a - g["rho_l"] * T_in - g["B"] * om) / g["J"]


@final
class StallSegmentPlant(StallDrive, SingleTendonODE, SingleTendonPlant):
    """The segment plant under the paper's stall coupling (final: build another plant from
    :class:`StallDrive`, :class:`SingleTendonODE` and :class:`SingleTendonPlant`)."""

    name = "stall"
    channels = COMMON_CHANNELS


@final
class DynamicSegmentPlant(DynamicDrive, SingleTendonODE, SingleTendonPlant):
    """The segment plant under the dynamic coupling (final)."""

    name = "dynamic"
    channels = {**COMMON_CHANNELS, "theta": "rad", "omega": "rad/s"}


#: Plant models by name (the ``coupling`` of simulate, TOML and the CLI).
PLANT_MODELS: dict[str, type[PlantModel]] = {}


def register_plant_model(cls: type[PlantModel]) -> type[PlantModel]:
    """Make a plant model class findable by its ``name`` (usable as a decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, PlantModel)):
        raise ValueError(f"a plant model must subclass PlantModel, got {cls!r}")
    PLANT_MODELS[cls.name] = cls
    return cls


register_plant_model(StallSegmentPlant)
register_plant_model(DynamicSegmentPlant)


def plant_model(params: TSMParams, model="stall") -> PlantModel:
    """The plant model ``model`` (a registered name, a PlantModel class, or an instance
    returned as is) for ``params``."""
    if isinstance(model, PlantModel):
        return model
    if isinstance(model, type) and issubclass(model, PlantModel):
        return model(params)
    if getattr(params, "pull_pull", False) and model in ("stall", "dynamic"):
        model = f"pull_pull_{model}"  # the coupling of the pull-pull drive (tsmdob.plant.pull_pull)
    if model not in PLANT_MODELS:
        raise ValueError(f"coupling must be one of {', '.join(PLANT_MODELS)}, got {model!r}")
    return PLANT_MODELS[model](params)
