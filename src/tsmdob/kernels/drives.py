"""How the motor meets the chain: the variants of the segment plant.

Each variant is a named-tuple class whose fields are the plant's parameters
(:data:`~tsmdob.kernels.layout.SEGMENT_PARAMS`, floats, so a plant is passed by value
and read by name) and one implementation of every hook below. The engine calls the hooks; numba resolves them
per variant at compile time (:mod:`tsmdob.kernels.variants`).

The drive state is ``[i_a, theta_l, omega_l]`` (current, shaft angle, shaft speed).

* :class:`StallPlant`, the paper's stall assumption: T_in = S(eta n_g K_t i_a / rho_l)
  (``k_torque`` i_a through the spring law S, so a tension-only tendon cannot push the
  pulley), back-EMF from theta_l' = -v_1/rho_l (``k_emf`` per m/s of v_1);
  the Newton unknowns are the segments' step displacements.
* :class:`DynamicPlant`: the shaft J theta'' + B theta' = eta n_g K_t i_a - rho_l T_in,
  eq. (2)/(4), pulls segment 1 through one more tendon spring,
  T_in = S(T_0 + k (q_1 + rho_l theta_l)); the shaft's angle step is one more unknown, placed first.

Electrical dynamics (1) in both: L i' + R i = u - e_b.
"""

from __future__ import annotations

from collections import namedtuple

from numba import njit

from .layout import SEGMENT_PARAMS
from .spring import spring_tension
from .variants import variant_hook

StallPlant = namedtuple("StallPlant", SEGMENT_PARAMS)
DynamicPlant = namedtuple("DynamicPlant", SEGMENT_PARAMS)

# ---- the hooks (one table of implementations each) ---------------------------------
_UNKNOWNS, _TENSION, _EMF, _SHAFT, _BEGIN, _PREDICT, _END, _RESIDUAL = ({} for _ in range(8))
_RES_WEIGHT, _UNK_WEIGHT, _JACOBIAN, _ACCEPT, _PROXIMAL = ({} for _ in range(5))

#: number of Newton unknowns the drive adds in front of the segments' (a literal)
drive_unknowns = variant_hook("drive_unknowns", "plant", _UNKNOWNS)
#: T_in at a state: (plant, q, i_a, theta) -> N
drive_tension = variant_hook("drive_tension", "plant, q, i_a, th", _TENSION)
#: back-EMF e_b: (plant, v, omega) -> V
drive_back_emf = variant_hook("drive_back_emf", "plant, v, om", _EMF)
#: shaft rates: (plant, i_a, omega, T_in) -> (theta', omega')
drive_shaft_rates = variant_hook("drive_shaft_rates", "plant, i_a, om, T_in", _SHAFT)
#: start of a step: (plant, v, i_a, om, T_in, inv_a, h, u_sum) -> (ic, di_x, H0) with
#: i(n+1) = ic + di_x dq[0] + di_f dq[-1]
drive_begin = variant_hook("drive_begin", "plant, v, i_a, om, T_in, inv_a, h, u_sum", _BEGIN)
#: Newton start for the drive's unknowns: (plant, dq, om, om_prev, h, first)
drive_predict = variant_hook("drive_predict", "plant, dq, om, om_prev, h, first", _PREDICT)
#: T_in(n+1) and its derivatives: (plant, dq, q1, i1, th, di_x, di_f) ->
#: (T_in1, dT_in/d dq[0], dT_in/d dq_1, dT_in/d dq_f)
drive_end_tension = variant_hook("drive_end_tension", "plant, dq, q1, i1, th, di_x, di_f", _END)
#: the drive's residual rows: (plant, dq, res, i1, T_in1, om, H0, h)
drive_residual = variant_hook("drive_residual", "plant, dq, res, i1, T_in1, om, H0, h", _RESIDUAL)
#: weight of residual row j in the convergence norm (to N): (plant, j)
drive_residual_weight = variant_hook("drive_residual_weight", "plant, j", _RES_WEIGHT)
#: weight of unknown j in the update test (to m): (plant, j)
drive_unknown_weight = variant_hook("drive_unknown_weight", "plant, j", _UNK_WEIGHT)
#: the drive's Jacobian entries, returns the corner kappa (row of dq_1, column of dq_f
#: in the stall plant); c1 is segment 1's friction coefficient at n+1:
#: (plant, phi_1, lo, di, up, c1, di_x, di_f, dTin_x, dTin_f, h) -> kappa
drive_jacobian = variant_hook("drive_jacobian", "plant, phi0, lo, di, up, c1, di_x, di_f, dTin_x, dTin_f, h", _JACOBIAN)
#: accept a step: (plant, dq, th, om, h) -> (th, om)
drive_accept = variant_hook("drive_accept", "plant, dq, th, om, h", _ACCEPT)
#: the tendon's displacement at the motor pulley, positive toward the motor: (plant, q, th) -> m
drive_proximal = variant_hook("drive_proximal", "plant, q, th", _PROXIMAL)


# ---- stall ------------------------------------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def _stall_unknowns(plant):
    return 0


@njit(cache=True, inline="always", error_model="numpy")
def _stall_tension(plant, q, i_a, th):
    return spring_tension(plant, plant.k_torque * i_a)[0]


@njit(cache=True, inline="always", error_model="numpy")
def _stall_emf(plant, v, om):
    return -plant.k_emf * v[0]


@njit(cache=True, inline="always", error_model="numpy")
def _stall_shaft(plant, i_a, om, T_in):
    return 0.0, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _stall_begin(plant, v, i_a, om, T_in, inv_a, h, u_sum):
    k_emf = plant.k_emf
    eb = _stall_emf(plant, v, om)
    ic = inv_a * ((plant.L / h - 0.5 * plant.R) * i_a + 0.5 * u_sum - 0.5 * eb)
    ic -= inv_a * 0.5 * (k_emf * v[0])  # eb(n+1) = -k_emf (2 dq_1/h - v_1)
    return ic, inv_a * k_emf / h, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _stall_predict(plant, dq, om, om_prev, h, first):
    pass


@njit(cache=True, inline="always", error_model="numpy")
def _stall_end(plant, dq, q1, i1, th, di_x, di_f):
    k_tq = plant.k_torque
    T, s = spring_tension(plant, k_tq * i1)
    dTin_x = s * k_tq * di_x  # d T_in / d dq_1
    return T, dTin_x, dTin_x, s * k_tq * di_f


@njit(cache=True, inline="always", error_model="numpy")
def _stall_residual(plant, dq, res, i1, T_in1, om, H0, h):
    pass


@njit(cache=True, inline="always", error_model="numpy")
def _unit_weight(plant, j):
    return 1.0


@njit(cache=True, inline="always", error_model="numpy")
def _stall_jacobian(plant, phi0, lo, di, up, c1, di_x, di_f, dTin_x, dTin_f, h):
    return 0.5 * (1.0 + 0.5 * c1 * phi0) * dTin_f  # d res_1 / d dq_f


@njit(cache=True, inline="always", error_model="numpy")
def _stall_accept(plant, dq, th, om, h):
    return th, om


@njit(cache=True, inline="always", error_model="numpy")
def _stall_proximal(plant, q, th):
    return -q[0]  # T_in acts on segment 1: the tendon winds on with it


# ---- dynamic ----------------------------------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_unknowns(plant):
    return 1


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_tension(plant, q, i_a, th):
    return spring_tension(plant, plant.T0 + plant.k * (q[0] + plant.rho_l * th))[0]


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_emf(plant, v, om):
    return plant.k_emf * om


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_shaft(plant, i_a, om, T_in):
    return om, (plant.k_torque * i_a - plant.rho_l * T_in - plant.B * om) / plant.J


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_begin(plant, v, i_a, om, T_in, inv_a, h, u_sum):
    k_emf = plant.k_emf
    eb = _dynamic_emf(plant, v, om)
    H0 = plant.k_torque * i_a - plant.rho_l * T_in - plant.B * om
    ic = inv_a * ((plant.L / h - 0.5 * plant.R) * i_a + 0.5 * u_sum - 0.5 * eb)
    ic -= inv_a * 0.5 * (-k_emf * om)  # eb(n+1) = k_emf (2 dth/h - om)
    return ic, -inv_a * k_emf / h, H0


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_predict(plant, dq, om, om_prev, h, first):
    dq[0] = h * om if first else 0.5 * h * (3.0 * om - om_prev)


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_end(plant, dq, q1, i1, th, di_x, di_f):
    k, rho_l = plant.k, plant.rho_l
    th1 = th + dq[0]
    T, s = spring_tension(plant, plant.T0 + k * (q1[0] + rho_l * th1))
    return T, s * k * rho_l, s * k, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_residual(plant, dq, res, i1, T_in1, om, H0, h):
    om1 = 2.0 * dq[0] / h - om
    H1 = plant.k_torque * i1 - plant.rho_l * T_in1 - plant.B * om1
    res[0] = plant.J * (om1 - om) / h - 0.5 * (H0 + H1)


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_res_weight(plant, j):
    return 1.0 / plant.rho_l if j == 0 else 1.0  # torque row -> N


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_unk_weight(plant, j):
    return plant.rho_l if j == 0 else 1.0  # angle -> m


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_jacobian(plant, phi0, lo, di, up, c1, di_x, di_f, dTin_x, dTin_f, h):
    rho_l, k_tq = plant.rho_l, plant.k_torque
    di[0] = 2.0 * plant.J / (h * h) - 0.5 * (k_tq * di_x - rho_l * dTin_x - plant.B * 2.0 / h)
    up[0] = 0.5 * dTin_x  # d res_0 / d dq_1 (dT_in/d dq_1 = dTin_x / rho_l)
    lo[1] = 0.5 * dTin_x * (1.0 + 0.5 * c1 * phi0)  # d res_1 / d dtheta
    return -0.5 * k_tq * di_f  # d res_0 / d dq_f


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_accept(plant, dq, th, om, h):
    return th + dq[0], 2.0 * dq[0] / h - om


@njit(cache=True, inline="always", error_model="numpy")
def _dynamic_proximal(plant, q, th):
    return plant.rho_l * th  # the pulley's rim


#: the hooks every drive implements, by name
DRIVE_HOOKS = {"unknowns": _UNKNOWNS, "tension": _TENSION, "back_emf": _EMF, "shaft_rates": _SHAFT, "begin": _BEGIN,
         "predict": _PREDICT, "end_tension": _END, "residual": _RESIDUAL, "residual_weight": _RES_WEIGHT,
         "unknown_weight": _UNK_WEIGHT, "jacobian": _JACOBIAN, "accept": _ACCEPT, "proximal": _PROXIMAL}


#: the stall coupling's implementations, by hook name
STALL_HOOKS = {"unknowns": _stall_unknowns, "tension": _stall_tension, "back_emf": _stall_emf,
               "shaft_rates": _stall_shaft, "begin": _stall_begin, "predict": _stall_predict,
               "end_tension": _stall_end, "residual": _stall_residual, "residual_weight": _unit_weight,
               "unknown_weight": _unit_weight, "jacobian": _stall_jacobian, "accept": _stall_accept,
               "proximal": _stall_proximal}
#: the dynamic coupling's implementations, by hook name
DYNAMIC_HOOKS = {"unknowns": _dynamic_unknowns, "tension": _dynamic_tension, "back_emf": _dynamic_emf,
                 "shaft_rates": _dynamic_shaft, "begin": _dynamic_begin, "predict": _dynamic_predict,
                 "end_tension": _dynamic_end, "residual": _dynamic_residual, "residual_weight": _dynamic_res_weight,
                 "unknown_weight": _dynamic_unk_weight, "jacobian": _dynamic_jacobian, "accept": _dynamic_accept,
                 "proximal": _dynamic_proximal}
