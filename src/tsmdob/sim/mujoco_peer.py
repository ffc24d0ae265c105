"""The MuJoCo cross-check of a joint chain (issue 27; the optional extra ``tsmdob[mujoco]``).

:func:`chain_mjcf` builds the chain of a :class:`~tsmdob.params.joints.JointChainParams`
in MJCF: hinge joints about parallel axes (z) along a planar chain (+y), each joint's
inertia as the hinge's ``armature`` (the links are massless, so MuJoCo's mass matrix is
diagonal like tsmdob's), its damping as the hinge's ``damping``; every pulley and idler a
cylinder on its joint's axis; every tendon a spatial tendon from a site on a carriage
(a slide joint standing for the motor pulley's take-up, driven with (R_m theta_m)_j)
over its idlers and pulley to an anchor site fixed to the joint it ends on, each wrap on
the side its ``side`` says (a sidesite). The tendon is a spring of stiffness E A / l at
its pretension. No collisions, no gravity.

Where the two differ by design: MuJoCo has no capstan friction along a sheath (its
tendons slide over their wrapping geoms without friction; ``frictionloss`` is a lumped
dry friction on the tendon's length, not T_out = T_in exp(-lambda)), no sheath at all
(the carriage is the motor end), and its tendon springs push when compressed (tsmdob's
tension-only tendons go slack). The geometry is planar (parallel joint axes).
"""

from __future__ import annotations

import numpy as np

from ..params.joints import JointChainParams
from ..routing import motor_matrix, tendon_stiffnesses
from .joints import motor_input
from .result import SimulationResult

__all__ = ["chain_mjcf", "mujoco_model", "mujoco_tendon_lengths", "mujoco_static_joint_angles",
           "simulate_mujoco", "require_mujoco"]


def require_mujoco():
    """The ``mujoco`` module, or an ImportError naming the extra that installs it."""
    try:
        import mujoco
    except ImportError as exc:
        raise ImportError("the MuJoCo cross-check needs the optional extra: pip install 'tsmdob[mujoco]'") from exc
    return mujoco


def _f(x) -> str:
    return " ".join(repr(float(a)) for a in np.atleast_1d(x))


def chain_mjcf(params: JointChainParams, *, link_length_m: float = 0.012, entry_depth_m: float = 0.02,
               exit_distance_m: float = 0.004, anchor_radius_factor: float = 1.5, anchor_beyond_rad: float = 0.5,
               idler_wrap_rad: float = 1.0, timestep_s: float = 1e-5) -> str:
    """The chain as an MJCF document (module docstring): joint k at ``link_length_m`` k along
    +y, the tendons entering ``entry_depth_m`` below joint 0, each anchored on its pulley at
    ``anchor_radius_factor`` times the radius, over the pulley's top (a wrap of about 90
    degrees at rest). Each tendon leaves its carriage straight up (+y) to a fixed exit site
    (the sheath's end) ``exit_distance_m`` from the first circle it meets; a tendon whose
    first circle is an idler comes into it from across, so that it wraps ``idler_wrap_rad``
    at rest (a wrap must stay positive over the joint's range: the routing's s r q holds
    only while the tendon touches), then runs through a via site on the idler's link to
    the next circle (from across again when that is an idler). A tendon must wrap the
    idler of every joint between the base and the joint it ends on (as in a wrist: one
    that passes a joint off its axis without a pulley has a moment arm there that the
    routing does not describe)."""
    ch = params.chain
    order = {name: k for k, name in enumerate(ch.joint_names)}
    sites = {k: [] for k in range(len(ch.joints))}  # sites on each link body
    geoms = {k: [] for k in range(len(ch.joints))}
    tendon_paths = []
    for k, jn in enumerate(ch.joints):
        geoms[k].append(f'<geom name="pulley_{jn.name}" type="cylinder" size="{_f(jn.pulley_radius_m)} 0.001"/>')
        for i, r in enumerate(jn.idler_radii_m):
            geoms[k].append(f'<geom name="idler_{jn.name}_{i}" type="cylinder" size="{_f(r)} 0.001"/>')
    carriages, exits = [], []

    def into_idler(r, s):  # a point the tendon comes from to wrap an idler (radius r, side s) idler_wrap_rad at rest
        w = idler_wrap_rad
        touch = r * np.array([-s * np.cos(w), -np.sin(w)])
        return touch - exit_distance_m * np.array([-s * np.sin(w), np.cos(w)])

    for t in ch.tendons:
        # the circles the tendon meets, proximal first: (joint index, radius, side, geom name)
        circles = sorted((order[w.joint], ch.joints[order[w.joint]].idler_radii_m[w.idler], w.side,
                          f"idler_{w.joint}_{w.idler}") for w in t.wraps)
        kend = order[t.joint]
        circles.append((kend, ch.joints[kend].pulley_radius_m, t.side, f"pulley_{t.joint}"))
        # s = +1 (tension turns the joint positive, about +z) runs on the joint's -x side
        k0, r0, s0, _ = circles[0]
        if len(circles) == 1:  # straight up into the pulley, leaving it at its -s x side
            exit_xy = np.array([-s0 * r0, -exit_distance_m])
        else:  # into the idler from the far side, so that it wraps idler_wrap_rad at rest
            exit_xy = into_idler(r0, s0)
        exits.append(f'<site name="exit_{t.name}" pos="{_f([*exit_xy, 0.0])}" size="0.0003"/>')
        carriages.append(f'<body name="carriage_{t.name}" pos="{_f([exit_xy[0], exit_xy[1] - entry_depth_m, 0.0])}">'
                         f'<joint name="take_up_{t.name}" type="slide" axis="0 -1 0" armature="1000"/>'
                         f'<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
                         f'<site name="entry_{t.name}" pos="0 0 0" size="0.0005"/></body>')
        path = [f'<site site="entry_{t.name}"/>', f'<site site="exit_{t.name}"/>']
        for n, (k, r, s, geom) in enumerate(circles):
            side = f"side_{t.name}_{n}"  # on the parent link, so it does not turn with the joint
            (sites[k - 1] if k > 0 else exits).append(
                f'<site name="{side}" pos="{_f([-s * 2.0 * r, link_length_m if k > 0 else 0.0, 0.0])}" size="0.0002"/>')
            path.append(f'<geom geom="{geom}" sidesite="{side}"/>')
            if n + 1 < len(circles):  # a via site on link k, toward the next circle
                k2, r2, s2, _ = circles[n + 1]
                via = f"via_{t.name}_{n}"
                if n + 2 < len(circles):  # the next is an idler: into it from across, as from the exit
                    xy = into_idler(r2, s2) + np.array([0.0, (k2 - k) * link_length_m])
                else:  # the next is the pulley: between the two circles on their sides
                    xy = np.array([-(s * r + s2 * r2) / 2, (k2 - k) * link_length_m / 2])
                pos = [*xy, 0.0]
                sites[k].append(f'<site name="{via}" pos="{_f(pos)}" size="0.0002"/>')
                path.append(f'<site site="{via}"/>')
        r_end = ch.joints[kend].pulley_radius_m
        beyond = anchor_beyond_rad
        anchor = anchor_radius_factor * r_end * np.array([t.side * np.sin(beyond), np.cos(beyond)])
        sites[kend].append(f'<site name="anchor_{t.name}" pos="{_f([*anchor, 0.0])}" '
                           f'size="0.0002"/>')
        path.append(f'<site site="anchor_{t.name}"/>')
        tendon_paths.append(f'<spatial name="{t.name}" stiffness="0" width="0.0002">' + "".join(path)
                            + "</spatial>")

    def body(k):
        jn = ch.joints[k]
        inner = body(k + 1) if k + 1 < len(ch.joints) else ""
        pos = [0.0, 0.0 if k == 0 else link_length_m, 0.0]
        return (f'<body name="link_{jn.name}" pos="{_f(pos)}">'
                f'<joint name="{jn.name}" type="hinge" axis="0 0 1" armature="{_f(jn.inertia_kg_m2)}" '
                f'damping="{_f(jn.damping_Nms_per_rad)}"/>'
                f'<inertial pos="0 0 0" mass="1e-9" diaginertia="1e-15 1e-15 1e-15"/>'
                + "".join(geoms[k]) + "".join(sites[k]) + inner + "</body>")

    return (f'<mujoco model="{params.name}"><compiler angle="radian"/>'
            f'<option timestep="{_f(timestep_s)}" gravity="0 0 0" integrator="implicitfast"/>'
            '<default><geom contype="0" conaffinity="0"/></default>'
            "<worldbody>" + "".join(exits) + "".join(carriages) + body(0) + "</worldbody>"
            "<tendon>" + "".join(tendon_paths) + "</tendon></mujoco>")


def mujoco_model(params: JointChainParams, *, stiffness_scale: float = 1.0, **kw):
    """(MjModel, MjData) of :func:`chain_mjcf`, each tendon a spring of stiffness
    ``stiffness_scale`` E A / l that holds its pretension T_0 at rest."""
    mujoco = require_mujoco()
    m = mujoco.MjModel.from_xml_string(chain_mjcf(params, **kw))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    k = stiffness_scale * tendon_stiffnesses(params)
    T0 = np.array([params.tendon_groups(j)[0].pretension_N for j in range(len(params.chain.tendons))])
    m.tendon_stiffness[:] = k
    m.tendon_lengthspring[:] = (d.ten_length - T0 / k)[:, None]
    mujoco.mj_forward(m, d)
    return m, d


def _dofs(m, params):
    mujoco = require_mujoco()
    jq = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in params.chain.joint_names]
    jv = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in params.chain.joint_names]
    cq = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"take_up_{t}")]
          for t in params.chain.tendon_names]
    cv = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"take_up_{t}")]
          for t in params.chain.tendon_names]
    return np.array(jq), np.array(jv), np.array(cq), np.array(cv)


def mujoco_tendon_lengths(params: JointChainParams, joint_angles_rad, **kw) -> np.ndarray:
    """MuJoCo's tendon path lengths at the joint angles (shape (..., joints)) minus those at
    q = 0, m, the carriages at rest: the routing says -R_q q."""
    mujoco = require_mujoco()
    m, d = mujoco_model(params, **kw)
    jq, _, _, _ = _dofs(m, params)
    L0 = d.ten_length.copy()
    Q = np.atleast_2d(np.asarray(joint_angles_rad, float))
    out = np.empty((Q.shape[0], len(params.chain.tendons)))
    for n, q in enumerate(Q):
        d.qpos[:] = 0.0
        d.qpos[jq] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_tendon(m, d)
        out[n] = d.ten_length - L0
    return out.reshape(np.shape(joint_angles_rad)[:-1] + (len(params.chain.tendons),))


def mujoco_static_joint_angles(params: JointChainParams, motor_angles_rad, *, stiffness_scale: float = 100.0,
                               **kw) -> np.ndarray:
    """The joint angles where MuJoCo's tendon forces balance with the carriages at the
    motors' take-up (R_m theta_m), rad: Newton on qfrc_passive at rest, tendons
    ``stiffness_scale`` times stiffer than E A / l (the stiff-tendon limit)."""
    from scipy.optimize import root

    mujoco = require_mujoco()
    m, d = mujoco_model(params, stiffness_scale=stiffness_scale, **kw)
    jq, jv, cq, _ = _dofs(m, params)
    take_up = motor_matrix(params) @ np.asarray(motor_angles_rad, float)

    def torque(q):
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[jq] = q
        d.qpos[cq] = take_up
        mujoco.mj_forward(m, d)
        return d.qfrc_passive[jv].copy()

    sol = root(torque, np.zeros(len(jq)), method="hybr", options={"xtol": 1e-12})
    scale = float(np.max(np.abs(torque(np.zeros(len(jq)))))) + 1e-300
    if np.max(np.abs(torque(sol.x))) > 1e-9 * scale:
        raise RuntimeError(f"MuJoCo's static balance did not converge: {sol.message}")
    return sol.x


def simulate_mujoco(params: JointChainParams, signal, duration_s: float, *, timestep_s: float = 1e-5,
                    output_dt_s: float = 1e-4, **kw) -> SimulationResult:
    """Drive MuJoCo's chain by the motor angles ``signal`` (the carriages follow R_m theta_m(t)
    and its rate, set before every step) and record ``joint_angle``, ``tendon_length`` (minus
    at rest) and ``tension`` (the springs' force, pulling positive)."""
    mujoco = require_mujoco()
    m, d = mujoco_model(params, timestep_s=timestep_s, **kw)
    jq, jv, cq, cv = _dofs(m, params)
    sig = motor_input(signal, len(params.chain.motors))
    Rm = motor_matrix(params)
    L0 = d.ten_length.copy()
    n_steps = int(round(duration_s / timestep_s))
    every = max(1, int(round(output_dt_s / timestep_s)))
    rows = []
    for n in range(n_steps + 1):
        t = n * timestep_s
        d.qpos[cq] = Rm @ sig.value(t)
        d.qvel[cv] = Rm @ sig.rate(t)
        if n % every == 0:
            mujoco.mj_forward(m, d)
            tension = m.tendon_stiffness * (d.ten_length - m.tendon_lengthspring[:, 0])
            rows.append((t, d.qpos[jq].copy(), d.ten_length - L0, tension, sig.value(t)))
        if n < n_steps:
            mujoco.mj_step(m, d)
    t, q, L, T, th = (np.array(c) for c in zip(*rows, strict=True))
    return SimulationResult({"time": t, "joint_angle": q, "tendon_length": L, "tension": T, "motor_angle": th},
                            {"time": "s", "joint_angle": "rad", "tendon_length": "m", "tension": "N",
                             "motor_angle": "rad"},
                            {"peer": f"mujoco {mujoco.__version__}", "timestep_s": timestep_s,
                             "integrator": "implicitfast"})
