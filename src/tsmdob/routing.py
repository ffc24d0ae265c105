"""The routing of a tendon-driven joint chain as matrices (issue 27), closed forms.

From the ``[joints]`` description (:class:`tsmdob.params.joints.JointChain`), never typed
in:

* the motor matrix R_m (tendons x motors), R_m[j, m] = sigma_j rho_m for tendon j's motor;
* the joint matrix R_q (tendons x joints), R_q[j, k] = s_jk r_jk: the side and radius of
  tendon j's pulley at its own joint, of each idler it wraps on a proximal joint, 0
  elsewhere (the structure matrix of a tendon-driven chain is R_q^T);
* the elongations l = R_m theta_m - R_q q, l_j = rho_m sigma_j theta_m - sum_k s_jk r_jk q_k
  (the path over a pulley of radius r on the joint's axis changes by -s r q: the
  moment arm);
* the joint torques tau = R_q^T T (virtual work: tau_k = -sum_j T_j dl_j/dq_k);
* the static joint angles in the stiff-tendon limit, the stiffness-weighted solution of
  R_q q = R_m theta_m (the minimum of sum_j k_j l_j^2 / 2 with the pretensions balanced):
  q = C theta_m, C = (R_q^T K R_q)^-1 R_q^T K R_m. For pull-pull pairs the equations are
  consistent and C does not depend on K.
"""

from __future__ import annotations

import numpy as np

from .params.joints import JointChain, JointChainParams

__all__ = ["motor_matrix", "joint_matrix", "tendon_elongations", "joint_torques", "coupling_matrix",
           "static_joint_angles", "tendon_stiffnesses", "routing_residual"]


def _chain(chain) -> JointChain:
    if isinstance(chain, JointChainParams):
        return chain.chain
    if not isinstance(chain, JointChain):
        raise ValueError(f"chain must be a JointChain or JointChainParams, got {type(chain).__name__}")
    return chain


def motor_matrix(chain) -> np.ndarray:
    """R_m, tendons x motors, m/rad: sigma_j rho_m in tendon j's motor's column."""
    ch = _chain(chain)
    R = np.zeros((len(ch.tendons), len(ch.motors)))
    for j, t in enumerate(ch.tendons):
        m = ch.motor_index(t.motor)
        R[j, m] = t.motor_side * ch.motors[m].pulley_radius_m
    return R


def joint_matrix(chain) -> np.ndarray:
    """R_q, tendons x joints, m/rad: s r at the pulley tendon j ends on and at each idler it wraps."""
    ch = _chain(chain)
    R = np.zeros((len(ch.tendons), len(ch.joints)))
    for j, t in enumerate(ch.tendons):
        k = ch.joint_index(t.joint)
        R[j, k] += t.side * ch.joints[k].pulley_radius_m
        for w in t.wraps:
            i = ch.joint_index(w.joint)
            R[j, i] += w.side * ch.joints[i].idler_radii_m[w.idler]
    return R


def tendon_elongations(chain, motor_angles_rad, joint_angles_rad) -> np.ndarray:
    """l = R_m theta_m - R_q q, m, for angles of shape (..., motors) and (..., joints)."""
    th = np.asarray(motor_angles_rad, float)
    q = np.asarray(joint_angles_rad, float)
    return th @ motor_matrix(chain).T - q @ joint_matrix(chain).T


def joint_torques(chain, tensions_N) -> np.ndarray:
    """tau = R_q^T T, N m, for tensions of shape (..., tendons)."""
    return np.asarray(tensions_N, float) @ joint_matrix(chain)


def tendon_stiffnesses(params: JointChainParams) -> np.ndarray:
    """k_j = E A / l of each tendon, N/m (the end-to-end stiffness of the frictionless tendon)."""
    return np.array([params.tendon_groups(j)[0].axial_stiffness_N / params.tendon_groups(j)[0].length_m
                     for j in range(len(params.chain.tendons))])


def coupling_matrix(chain, stiffness_N_per_m=None) -> np.ndarray:
    """C, joints x motors: q = C theta_m in the stiff-tendon limit (module docstring).

    ``stiffness_N_per_m`` weighs the tendons (default: equal; a JointChainParams' own
    stiffnesses when given one); it matters only where the routing is not consistent."""
    if stiffness_N_per_m is None:
        stiffness_N_per_m = tendon_stiffnesses(chain) if isinstance(chain, JointChainParams) \
            else np.ones(len(_chain(chain).tendons))
    K = np.diag(np.asarray(stiffness_N_per_m, float))
    Rq, Rm = joint_matrix(chain), motor_matrix(chain)
    A = Rq.T @ K @ Rq
    if np.linalg.matrix_rank(A) < A.shape[0]:
        raise ValueError("the routing leaves a joint unconstrained (R_q has rank "
                         f"{np.linalg.matrix_rank(Rq)} < {Rq.shape[1]} joints): check the tendons' joints and wraps")
    return np.linalg.solve(A, Rq.T @ K @ Rm)


def static_joint_angles(chain, motor_angles_rad, stiffness_N_per_m=None) -> np.ndarray:
    """q = C theta_m, rad, the stiff-tendon limit (shape (..., joints))."""
    return np.asarray(motor_angles_rad, float) @ coupling_matrix(chain, stiffness_N_per_m).T


def routing_residual(chain) -> float:
    """max abs of R_q C - R_m, m/rad: 0 when every tendon's elongation vanishes at the static
    angles (consistent routing, e.g. pull-pull pairs); > 0 when the motors stretch some
    tendons against each other."""
    return float(np.max(np.abs(joint_matrix(chain) @ coupling_matrix(chain) - motor_matrix(chain))))
