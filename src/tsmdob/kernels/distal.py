"""How the chain meets the robot: the distal end, as hooks dispatched on the plant's
kernel type like the drive's (:mod:`tsmdob.kernels.variants`).

* :data:`ANCHOR`, the paper's simulation: the last spring is tied to a fixed anchor
  (q_{f+1} = 0) and F_ext = c_y T_out, eq. (3) at rest.
* :data:`JOINT`, a moving robot joint (3) against an environment at the contact:
  the tendon's distal end winds on the joint pulley, q_{f+1} = -rho_r theta_r (the
  joint turns by theta_r > 0 when the tendon pulls it toward the motor), and
      J_r theta_r'' + B_r theta_r' = rho_r T_out - h F_ext,
      F_ext = c_y T_0 + K_e x_c + D_e x_c',  x_c = h theta_r
  with the environment's stiffness K_e and damping D_e at the contact (x_c > 0 presses
  into it; c_y T_0 is its preload that holds the pretension at rest). The joint's angle
  step is one more Newton unknown, placed last, and its state (theta_r, omega_r)
  follows the controller's in the state vector.
"""

from __future__ import annotations

from numba import njit

from .spring import spring_tension
from .variants import variant_hook

_UNK, _POS, _FORCE, _LOAD, _STORE, _PRED, _RES, _JAC, _ACC, _RW, _UW = ({} for _ in range(11))

#: Newton unknowns the distal end adds after the segments' (a literal)
distal_unknowns = variant_hook("distal_unknowns", "plant", _UNK)
#: (q_{f+1}, v_{f+1}) at the joint state: (plant, th, om)
distal_position = variant_hook("distal_position", "plant, th, om", _POS)
#: (F_ext, dF_ext/dq_f, dF_ext/dtheta) at positions q and joint state: (plant, q, th, om, h)
#: (the derivative in theta is that of a trapezoidal step: d om1 / d dtheta = 2/h)
distal_force = variant_hook("distal_force", "plant, q, th, om, h", _FORCE)
#: the joint state from the state vector at ``base``: (plant, state, base) -> (th, om)
distal_load = variant_hook("distal_load", "plant, state, base", _LOAD)
#: write the joint state back: (plant, state, base, th, om)
distal_store = variant_hook("distal_store", "plant, state, base, th, om", _STORE)
#: Newton start for the joint's unknown: (plant, dq, om, om_prev, h, first)
distal_predict = variant_hook("distal_predict", "plant, dq, om, om_prev, h, first", _PRED)
#: the joint's residual row: (plant, dq, res, T_out1, F1, th, om, H0, h)
distal_residual = variant_hook("distal_residual", "plant, dq, res, T_out1, F1, th, om, H0, h", _RES)
#: the joint's Jacobian entries (row and column n-1, and up[n-2] of segment f's row):
#: (plant, lo, di, up, c_f, phi_f, kt_f, dF_th, h)
distal_jacobian = variant_hook("distal_jacobian", "plant, lo, di, up, c_f, phi_f, kt_f, dF_th, h", _JAC)
#: accept a step: (plant, dq, th, om, h) -> (th, om)
distal_accept = variant_hook("distal_accept", "plant, dq, th, om, h", _ACC)
#: weight of the joint's residual row in the convergence norm (to N): (plant)
distal_residual_weight = variant_hook("distal_residual_weight", "plant", _RW)
#: weight of the joint's unknown in the update test (to m): (plant)
distal_unknown_weight = variant_hook("distal_unknown_weight", "plant", _UW)

#: the hooks every distal end implements, by name
DISTAL_HOOKS = {"distal_unknowns": _UNK, "distal_position": _POS, "distal_force": _FORCE, "distal_load": _LOAD,
                "distal_store": _STORE, "distal_predict": _PRED, "distal_residual": _RES,
                "distal_jacobian": _JAC, "distal_accept": _ACC, "distal_residual_weight": _RW,
                "distal_unknown_weight": _UW}


# ---- fixed anchor --------------------------------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def _anchor_unknowns(plant):
    return 0


@njit(cache=True, inline="always", error_model="numpy")
def _anchor_position(plant, th, om):
    return 0.0, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _anchor_force(plant, q, th, om, h):
    T, s = spring_tension(plant, plant.T0 - plant.k * q[q.shape[0] - 1])
    return plant.c_y * T, -plant.c_y * plant.k * s, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _anchor_load(plant, state, base):
    return 0.0, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _anchor_store(plant, state, base, th, om):
    pass


@njit(cache=True, inline="always", error_model="numpy")
def _anchor_predict(plant, dq, om, om_prev, h, first):
    pass


@njit(cache=True, inline="always", error_model="numpy")
def _anchor_residual(plant, dq, res, T_out1, F1, th, om, H0, h):
    pass


@njit(cache=True, inline="always", error_model="numpy")
def _anchor_jacobian(plant, lo, di, up, c_f, phi_f, kt_f, dF_th, h):
    pass


@njit(cache=True, inline="always", error_model="numpy")
def _anchor_accept(plant, dq, th, om, h):
    return th, om


@njit(cache=True, inline="always", error_model="numpy")
def _unit(plant):
    return 1.0


# ---- moving joint against an environment ---------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def _joint_unknowns(plant):
    return 1


@njit(cache=True, inline="always", error_model="numpy")
def _joint_position(plant, th, om):
    return -plant.rho_r * th, -plant.rho_r * om


@njit(cache=True, inline="always", error_model="numpy")
def _joint_force(plant, q, th, om, h):
    hc = plant.h_c
    return (plant.c_y * plant.T0 + plant.K_env * hc * th + plant.D_env * hc * om, 0.0,
            hc * (plant.K_env + 2.0 * plant.D_env / h))


@njit(cache=True, inline="always", error_model="numpy")
def _joint_load(plant, state, base):
    return state[base], state[base + 1]


@njit(cache=True, inline="always", error_model="numpy")
def _joint_store(plant, state, base, th, om):
    state[base] = th
    state[base + 1] = om


@njit(cache=True, inline="always", error_model="numpy")
def _joint_predict(plant, dq, om, om_prev, h, first):
    n = dq.shape[0]
    dq[n - 1] = h * om if first else 0.5 * h * (3.0 * om - om_prev)


@njit(cache=True, inline="always", error_model="numpy")
def _joint_residual(plant, dq, res, T_out1, F1, th, om, H0, h):
    n = dq.shape[0]
    om1 = 2.0 * dq[n - 1] / h - om
    H1 = plant.rho_r * T_out1 - plant.h_c * F1 - plant.B_r * om1
    res[n - 1] = plant.J_r * (om1 - om) / h - 0.5 * (H0 + H1)


@njit(cache=True, inline="always", error_model="numpy")
def _joint_jacobian(plant, lo, di, up, c_f, phi_f, kt_f, dF_th, h):
    n = di.shape[0]
    rho, b = plant.rho_r, plant.b
    # T_out = S(T_0 + k (q_{f+1} - q_f)), q_{f+1} = -rho_r theta_r
    dT_th = -rho * kt_f
    # the joint's row: J (om1 - om)/h - (rho T_out - h_c F - B om1)/2
    di[n - 1] = 2.0 * plant.J_r / (h * h) - 0.5 * (rho * dT_th - plant.h_c * dF_th - plant.B_r * 2.0 / h)
    lo[n - 1] = 0.5 * rho * kt_f  # d/d dq_f through T_out (dT_out/d dq_f = -kt_f)
    # segment f's row: G_f = b (v_{f+1} - 2 v_f + v_{f-1}) + T_out - T_{f-1} - c N
    dG_th = b * (2.0 / h) * (-rho) + (1.0 - 0.5 * c_f * phi_f) * dT_th
    up[n - 2] = -0.5 * dG_th


@njit(cache=True, inline="always", error_model="numpy")
def _joint_accept(plant, dq, th, om, h):
    n = dq.shape[0]
    return th + dq[n - 1], 2.0 * dq[n - 1] / h - om


@njit(cache=True, inline="always", error_model="numpy")
def _joint_res_weight(plant):
    return 1.0 / plant.rho_r  # torque row -> N


@njit(cache=True, inline="always", error_model="numpy")
def _joint_unk_weight(plant):
    return plant.rho_r  # angle -> m


#: the paper's fixed anchor, by hook name
ANCHOR = {"distal_unknowns": _anchor_unknowns, "distal_position": _anchor_position, "distal_force": _anchor_force,
          "distal_load": _anchor_load, "distal_store": _anchor_store, "distal_predict": _anchor_predict,
          "distal_residual": _anchor_residual, "distal_jacobian": _anchor_jacobian, "distal_accept": _anchor_accept,
          "distal_residual_weight": _unit, "distal_unknown_weight": _unit}
#: a moving joint (3) against an environment, by hook name
JOINT = {"distal_unknowns": _joint_unknowns, "distal_position": _joint_position, "distal_force": _joint_force,
         "distal_load": _joint_load, "distal_store": _joint_store, "distal_predict": _joint_predict,
         "distal_residual": _joint_residual, "distal_jacobian": _joint_jacobian, "distal_accept": _joint_accept,
         "distal_residual_weight": _joint_res_weight, "distal_unknown_weight": _joint_unk_weight}
